# Geometric room acoustics on a map: image sources, ray tracing, ISO 3382 parameters, impulse
# responses (WAV through Debian's libsndfile).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
file(GLOB SONOMAP_SIMULATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
sonomap_module(simulation SOURCES ${SONOMAP_SIMULATION_SOURCES}
  DEPS Sonomap::core Sonomap::map Sonomap::acoustics
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::SNDFILE)
