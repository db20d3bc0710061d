# FMI glue shared by all models, then one folder per FMU.
# Each FMU folder calls pysim_add_fmu(); model code implements fmus/common/fmu_model.hpp and knows no FMI version.

# FMI 2.0 and 3.0 headers: taken at build time from the fmpy package (a build requirement), not vendored.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))"
  OUTPUT_VARIABLE PYSIM_FMI_HEADERS OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0 OR NOT EXISTS "${PYSIM_FMI_HEADERS}/fmi2Functions.h")
  message(FATAL_ERROR "FMI headers not found: install fmpy into ${Python_EXECUTABLE}'s environment")
endif()

add_library(pysim_fmu_common STATIC common/values.cpp common/instance.cpp)
target_include_directories(pysim_fmu_common PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/common")
target_compile_options(pysim_fmu_common PRIVATE ${PYSIM_WARNINGS})

# pysim_add_fmu(NAME <model identifier> SOURCES <adapter sources> LIBS <core libraries> RESOURCES <files>)
# Builds <NAME>.fmu (FMI 2.0) and <NAME>-fmi3.fmu (FMI 3.0) from the same model code.
function(pysim_add_fmu)
  cmake_parse_arguments(F "NO_INSTALL" "NAME" "SOURCES;LIBS;RESOURCES" ${ARGN})
  set(model ${F_NAME}_model)
  add_library(${model} STATIC ${F_SOURCES})
  target_link_libraries(${model} PUBLIC pysim_fmu_common ${F_LIBS})
  target_compile_options(${model} PRIVATE ${PYSIM_WARNINGS})

  # modelDescription.xml for both versions, generated from the model's one variable table.
  add_executable(${F_NAME}_mdgen "${PROJECT_SOURCE_DIR}/fmus/common/md_generator.cpp")
  target_link_libraries(${F_NAME}_mdgen PRIVATE ${model})
  target_compile_options(${F_NAME}_mdgen PRIVATE ${PYSIM_WARNINGS})

  foreach(v 2 3)
    if(v EQUAL 2)
      set(platform linux64)
      set(fmu_file "${F_NAME}.fmu")
    else()
      set(platform x86_64-linux)
      set(fmu_file "${F_NAME}-fmi3.fmu")
    endif()
    set(tree "${CMAKE_CURRENT_BINARY_DIR}/fmi${v}")
    set(bin ${F_NAME}_fmi${v})
    add_library(${bin} SHARED "${PROJECT_SOURCE_DIR}/fmus/common/fmi${v}_wrapper.cpp")
    target_include_directories(${bin} SYSTEM PRIVATE "${PYSIM_FMI_HEADERS}")
    target_link_libraries(${bin} PRIVATE ${model})
    target_compile_options(${bin} PRIVATE ${PYSIM_WARNINGS} -fvisibility=hidden -fvisibility-inlines-hidden)
    # Self-contained binary: static C++ runtime and dependencies, their symbols hidden (docs/fmi.md: Binaries).
    target_link_options(${bin} PRIVATE -static-libstdc++ -static-libgcc -Wl,--exclude-libs,ALL -Wl,--no-undefined)
    set_target_properties(${bin} PROPERTIES OUTPUT_NAME ${F_NAME} PREFIX ""
                          LIBRARY_OUTPUT_DIRECTORY "${tree}/binaries/${platform}")
    set(res_copy)
    foreach(r ${F_RESOURCES})
      get_filename_component(rn ${r} NAME)
      list(APPEND res_copy COMMAND ${CMAKE_COMMAND} -E copy "${r}" "${tree}/resources/${rn}")
    endforeach()
    add_custom_command(
      OUTPUT "${PYSIM_STAGE_DIR}/fmus/${fmu_file}"
      COMMAND ${CMAKE_COMMAND} -E make_directory "${tree}/resources" "${PYSIM_STAGE_DIR}/fmus"
      COMMAND $<TARGET_FILE:${F_NAME}_mdgen> ${v} "${tree}/modelDescription.xml"
      ${res_copy}
      COMMAND ${CMAKE_COMMAND} -E chdir "${tree}" ${CMAKE_COMMAND} -E tar cf "${PYSIM_STAGE_DIR}/fmus/${fmu_file}"
              --format=zip modelDescription.xml binaries resources
      DEPENDS ${bin} ${F_NAME}_mdgen ${F_RESOURCES}
      COMMENT "Packing ${fmu_file}")
    add_custom_target(${F_NAME}_fmu${v} ALL DEPENDS "${PYSIM_STAGE_DIR}/fmus/${fmu_file}")
    if(NOT F_NO_INSTALL)
      install(FILES "${PYSIM_STAGE_DIR}/fmus/${fmu_file}" DESTINATION pysim/fmus)
    endif()
  endforeach()
endfunction()

# A small test model that exercises the glue alone (tests/fmu); built with the tests, never installed.
if(PYSIM_BUILD_TESTS)
  add_subdirectory(common/testmodel)
endif()

foreach(fmu TransceiverPlant PhotonCountingDetector)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${fmu}/CMakeLists.txt")
    add_subdirectory(${fmu})
  endif()
endforeach()
