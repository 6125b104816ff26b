# The web viewer: `sonomap view` (a static HTTP server, checked over raw sockets) and the three.js
# viewer end to end in headless Chromium (Playwright). Both carry the label `web`.
add_test(NAME web_server COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_view_server.py)
set_tests_properties(web_server PROPERTIES ENVIRONMENT "SONOMAP_BIN=$<TARGET_FILE:sonomap>"
                     LABELS web TIMEOUT 120)

# Screenshots: ${CMAKE_BINARY_DIR}/test-artifacts/viewer.png (material view, floor picked) and
# viewer-color.png. Skips (exit 77) without chromium, node or web/node_modules, fails in CI.
add_test(NAME web_viewer
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_viewer_test.sh $<TARGET_FILE:sonomap>
          ${PROJECT_SOURCE_DIR}/web ${CMAKE_BINARY_DIR}/test-artifacts ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(web_viewer PROPERTIES LABELS web TIMEOUT 600 SKIP_RETURN_CODE 77)
