file(GLOB SONOMAP_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# ROS bag chunks are bz2 or lz4 (the LZ4 frame format roslz4 writes).
find_package(BZip2 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
sonomap_module(io SOURCES ${SONOMAP_IO_SOURCES}
  DEPS Sonomap::core PRIVATE_DEPS Sonomap::opencv_core Sonomap::opencv_imgproc Sonomap::opencv_imgcodecs
  BZip2::BZip2 PkgConfig::LZ4)
