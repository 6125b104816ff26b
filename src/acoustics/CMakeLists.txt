file(GLOB SONOMAP_ACOUSTICS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
sonomap_module(acoustics SOURCES ${SONOMAP_ACOUSTICS_SOURCES}
  DEPS Sonomap::core Sonomap::map PRIVATE_DEPS nlohmann_json::nlohmann_json)
