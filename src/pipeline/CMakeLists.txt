file(GLOB SONOMAP_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The run: config, frame loop, real-time worker, checkpoints, and the perception chain and outputs
# of a mapping run (so it links the modules a run uses).
sonomap_module(pipeline SOURCES ${SONOMAP_PIPELINE_SOURCES}
               DEPS Sonomap::core Sonomap::io Sonomap::map Sonomap::perception Sonomap::acoustics
               PRIVATE_DEPS yaml-cpp Sonomap::export Sonomap::render)
