# pysim_common: header-only interface numbers shared by the core libraries (pysim/focal_plane.hpp).
add_library(pysim_common INTERFACE)
target_include_directories(pysim_common INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_compile_features(pysim_common INTERFACE cxx_std_17)
