file(GLOB SONOMAP_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
sonomap_module(pipeline SOURCES ${SONOMAP_PIPELINE_SOURCES} DEPS Sonomap::core Sonomap::io Sonomap::map
               PRIVATE_DEPS yaml-cpp)
