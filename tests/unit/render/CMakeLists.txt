# Every test_*.cpp here is one GoogleTest binary linked against Sonomap::render.
if(NOT TARGET Sonomap::render)
  return()
endif()
file(GLOB SONOMAP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${SONOMAP_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  sonomap_add_gtest(${name} SOURCES ${source}
    DEPS Sonomap::render Sonomap::map Sonomap::io Sonomap::perception Sonomap::opencv_core Sonomap::opencv_imgcodecs)
endforeach()
