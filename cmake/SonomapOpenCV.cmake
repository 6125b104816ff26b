# Debian's split OpenCV -dev packages (core, imgproc, imgcodecs, dnn) ship headers and libraries but
# no CMake package config (that comes only with the full libopencv-dev, which pulls in VTK), so the
# imported targets Sonomap::opencv_<module> are made here.
find_path(SONOMAP_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs dnn)
  if(TARGET Sonomap::opencv_${module})
    continue()  # included again (sonomapConfig.cmake in a project that has them)
  endif()
  find_library(SONOMAP_OPENCV_${module}_LIBRARY NAMES opencv_${module} REQUIRED)
  add_library(Sonomap::opencv_${module} UNKNOWN IMPORTED)
  set_target_properties(Sonomap::opencv_${module} PROPERTIES
    IMPORTED_LOCATION ${SONOMAP_OPENCV_${module}_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${SONOMAP_OPENCV_INCLUDE_DIR})
endforeach()
