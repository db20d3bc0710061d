# pysim_transceiver: the isolator plant of the paper's Figure 1 on pysim_multibody, its LVDTs (eqs. 1-3),
# K_pose and K_vcf (eqs. 4-5) and the optics (eqs. 6-19).

# Embed the description so that the FMU needs no file; re-configure when it changes.
set(_sys "${CMAKE_CURRENT_SOURCE_DIR}/data/transceiver.sys")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_sys}")
file(READ "${_sys}" PYSIM_TRANSCEIVER_SYS)
if(PYSIM_TRANSCEIVER_SYS MATCHES "\\)PYSIM_SYS\"")
  message(FATAL_ERROR "${_sys} contains the raw-string delimiter )PYSIM_SYS\"")
endif()
configure_file(src/builtin_description.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/builtin_description.cpp" @ONLY)

add_library(pysim_transceiver STATIC
  src/optics.cpp
  src/sensors.cpp
  src/transceiver_model.cpp
  src/plant.cpp
  src/linearize.cpp
  "${CMAKE_CURRENT_BINARY_DIR}/builtin_description.cpp")
target_include_directories(pysim_transceiver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pysim_transceiver PUBLIC pysim_multibody pysim_common Eigen3::Eigen)
target_compile_options(pysim_transceiver PRIVATE ${PYSIM_WARNINGS})
