# Fuzz targets, one per reader (docs/reliability.md). Each fuzz_<name>.cpp defines
# LLVMFuzzerTestOneInput and is built twice:
#   - always (with tests): replay_<name>, a plain executable that runs the committed seed corpus
#     (corpus/<name>/) and crash reproducers (regressions/<name>/) through the reader, registered
#     with ctest as Fuzz.Replay.<name>, so the normal gcc build and CI keep them fixed;
#   - with -DSONOMAP_FUZZ=ON (clang only): fuzz_<name>, the libFuzzer binary (scripts/fuzz-smoke).

# target name -> libraries it needs; the private include folder it reaches into (src/<module>).
set(SONOMAP_FUZZ_TARGETS map_file obj ply tum_lists pose image_header label_image)
set(SONOMAP_FUZZ_map_file_DEPS Sonomap::map)
set(SONOMAP_FUZZ_map_file_INCLUDE ${PROJECT_SOURCE_DIR}/src/map)
set(SONOMAP_FUZZ_obj_DEPS Sonomap::export)
set(SONOMAP_FUZZ_ply_DEPS Sonomap::export)
set(SONOMAP_FUZZ_tum_lists_DEPS Sonomap::io)
set(SONOMAP_FUZZ_tum_lists_INCLUDE ${PROJECT_SOURCE_DIR}/src/io)
set(SONOMAP_FUZZ_pose_DEPS Sonomap::io)
set(SONOMAP_FUZZ_pose_INCLUDE ${PROJECT_SOURCE_DIR}/src/io)
set(SONOMAP_FUZZ_image_header_DEPS Sonomap::core)
set(SONOMAP_FUZZ_label_image_DEPS Sonomap::io)
set(SONOMAP_FUZZ_label_image_INCLUDE ${PROJECT_SOURCE_DIR}/src/io)
# The config loader lands with the pipeline's map_config.cpp.
if(EXISTS ${PROJECT_SOURCE_DIR}/src/pipeline/map_config.cpp)
  list(APPEND SONOMAP_FUZZ_TARGETS map_config)
  set(SONOMAP_FUZZ_map_config_DEPS Sonomap::pipeline)
endif()

foreach(name ${SONOMAP_FUZZ_TARGETS})
  set(deps ${SONOMAP_FUZZ_${name}_DEPS})
  list(GET deps 0 first_dep)
  if(NOT TARGET ${first_dep})
    continue()
  endif()
  set(source ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  if(SONOMAP_BUILD_TESTS)
    add_executable(replay_${name} ${source} replay_main.cpp)
    target_link_libraries(replay_${name} PRIVATE ${deps})
    target_include_directories(replay_${name} PRIVATE ${SONOMAP_FUZZ_${name}_INCLUDE})
    sonomap_target_defaults(replay_${name})
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    endif()
    add_test(NAME Fuzz.Replay.${name} COMMAND replay_${name} ${inputs})
    set_tests_properties(Fuzz.Replay.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
  if(SONOMAP_FUZZ)
    add_executable(fuzz_${name} ${source})
    target_link_libraries(fuzz_${name} PRIVATE ${deps})
    target_include_directories(fuzz_${name} PRIVATE ${SONOMAP_FUZZ_${name}_INCLUDE})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    sonomap_target_defaults(fuzz_${name})
  endif()
endforeach()

# The libFuzzer binaries this configuration builds, for scripts/fuzz-smoke.
if(SONOMAP_FUZZ)
  set(built "")
  foreach(name ${SONOMAP_FUZZ_TARGETS})
    if(TARGET fuzz_${name})
      string(APPEND built "${name}\n")
    endif()
  endforeach()
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/targets.txt "${built}")
endif()
