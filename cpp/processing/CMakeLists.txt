# Portable detector processing (paper sections 3.1, 3.2, 3.4): plain C++17, no FMI, no Python, no Eigen.
add_library(pysim_processing STATIC src/processor.cpp src/statistics.cpp src/phase.cpp)
target_include_directories(pysim_processing PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_compile_features(pysim_processing PUBLIC cxx_std_17)
target_link_libraries(pysim_processing PUBLIC pysim_common)
target_compile_options(pysim_processing PRIVATE ${PYSIM_WARNINGS})
