# Tests of the TFLite -> ONNX converter (tools/tflite2onnx), scripts/fetch-models and
# `sonomap models`. They are Python unittest modules run with Debian's /usr/bin/python3 (which has
# python3-onnx and python3-numpy from scripts/setup); the label agreement of converted networks is
# measured with OpenCV DNN through the small helper below.
add_executable(sonomap_onnx_agreement onnx_agreement.cpp)
target_link_libraries(sonomap_onnx_agreement PRIVATE Sonomap::opencv_core Sonomap::opencv_imgproc
                      Sonomap::opencv_imgcodecs Sonomap::opencv_dnn)
sonomap_target_defaults(sonomap_onnx_agreement)

set(SONOMAP_MODELS_TEST_ENV
  "SONOMAP_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "SONOMAP_ONNX_AGREEMENT=$<TARGET_FILE:sonomap_onnx_agreement>"
  "SONOMAP_BIN=$<TARGET_FILE:sonomap>")

foreach(module test_flatbuf test_converter test_fetch_models test_models_cli test_agreement
               test_input_size test_autoseg)
  add_test(NAME Models.${module}
           COMMAND /usr/bin/python3 -m unittest -v ${module}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(Models.${module} PROPERTIES ENVIRONMENT "${SONOMAP_MODELS_TEST_ENV}"
                       LABELS models)
endforeach()
set_tests_properties(Models.test_agreement PROPERTIES TIMEOUT 900)
