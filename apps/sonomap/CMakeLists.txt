# The viewer's HTTP request parsing, a library of its own so that fuzz/ can link it.
add_library(sonomap_http STATIC http_request.cpp)
target_include_directories(sonomap_http PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
sonomap_target_defaults(sonomap_http)

# One cmd_<name>.cpp per subcommand family; each defines a register function called from main.cpp.
file(GLOB SONOMAP_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(sonomap main.cpp command.cpp map_run.cpp map_config_flags.cpp material_options.cpp
  bench_scenes.cpp ${SONOMAP_COMMAND_SOURCES})
target_link_libraries(sonomap PRIVATE Sonomap::core CLI11::CLI11 nlohmann_json::nlohmann_json
                                      sonomap_http)
foreach(module io perception map acoustics simulation export pipeline render)
  if(TARGET Sonomap::${module})
    target_link_libraries(sonomap PRIVATE Sonomap::${module})
  endif()
endforeach()
target_compile_definitions(sonomap PRIVATE SONOMAP_DATA_DIR="${SONOMAP_DATA_DIR}"
                                         SONOMAP_WEB_DIR="${PROJECT_SOURCE_DIR}/web/dist")
sonomap_target_defaults(sonomap)
# The benchmark subcommand times the real OctoMap library as its baseline.
target_link_libraries(sonomap PRIVATE Sonomap::octomap)
