# PhotonCountingDetector FMU (FMI 2.0 and 3.0) over the detector library; the readme travels in resources.
pysim_add_fmu(NAME PhotonCountingDetector SOURCES model.cpp LIBS pysim_detector
              RESOURCES "${CMAKE_CURRENT_SOURCE_DIR}/readme.md")
