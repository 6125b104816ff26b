file(GLOB SONOMAP_PERCEPTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
sonomap_module(perception SOURCES ${SONOMAP_PERCEPTION_SOURCES}
  DEPS Sonomap::core
  PRIVATE_DEPS Sonomap::opencv_core Sonomap::opencv_imgproc Sonomap::opencv_imgcodecs Sonomap::opencv_dnn
               nlohmann_json::nlohmann_json)
