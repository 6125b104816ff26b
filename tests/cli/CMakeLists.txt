# End-to-end checks of the sonomap command line: outputs, exit codes and error messages.
add_test(NAME Cli.MapInfoDemoAndErrors
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_map_cli.sh $<TARGET_FILE:sonomap> ${PROJECT_SOURCE_DIR}/../shared)
set_tests_properties(Cli.MapInfoDemoAndErrors PROPERTIES LABELS cli TIMEOUT 600)

# The CLI on bad files: exact messages and exit codes (docs/reliability.md).
add_test(NAME Cli.BadInput
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_bad_input.sh $<TARGET_FILE:sonomap> ${PROJECT_SOURCE_DIR}/../shared)
set_tests_properties(Cli.BadInput PROPERTIES LABELS cli TIMEOUT 600)

# sonomap render / render-frames: PNG outputs, sizes and error paths (docs/renders.md).
add_test(NAME Cli.Render
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_render_cli.sh $<TARGET_FILE:sonomap>)
set_tests_properties(Cli.Render PROPERTIES LABELS cli TIMEOUT 600)

# sonomap map end to end: config, outputs, real-time, guards, SIGKILL + --resume (docs/pipeline.md).
add_test(NAME Cli.MapPipeline
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_map_pipeline_cli.sh $<TARGET_FILE:sonomap>)
set_tests_properties(Cli.MapPipeline PROPERTIES LABELS cli TIMEOUT 900)

# sonomap eval labels / stability: exact scores on synthetic scenes, bad ground truth, and the
# label-quality targets on the real NYUv2 dev frames (docs/evaluation.md).
add_test(NAME Cli.Eval
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_cli.sh $<TARGET_FILE:sonomap> ${PROJECT_SOURCE_DIR}/../shared)
set_tests_properties(Cli.Eval PROPERTIES LABELS cli TIMEOUT 600)

# sonomap simulate: a box mesh against its analytic images, a demo scan closed by its envelope,
# the WAV and JSON outputs, bad input (docs/simulation.md).
add_test(NAME Cli.Simulate
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_simulate_cli.sh $<TARGET_FILE:sonomap>)
set_tests_properties(Cli.Simulate PROPERTIES LABELS cli TIMEOUT 600)

# sonomap write-bag and ROS bag input: maps from bags equal the datasets', bad bags (docs/datasets.md).
add_test(NAME Cli.Bag
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_bag_cli.sh $<TARGET_FILE:sonomap> ${PROJECT_SOURCE_DIR}/../shared)
set_tests_properties(Cli.Bag PROPERTIES LABELS cli TIMEOUT 600)
