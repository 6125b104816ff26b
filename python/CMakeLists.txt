# The `sonomap` Python module (pybind11), built into ${CMAKE_CURRENT_BINARY_DIR} next to its type
# stub; tests in python/tests run with PYTHONPATH set to that folder (docs/python.md).
# NO_EXTRAS: no LTO (GCC 12 reports false -Wstringop-overflow warnings at LTO link time).
pybind11_add_module(sonomap_python MODULE NO_EXTRAS sonomap_module.cpp)
set_target_properties(sonomap_python PROPERTIES OUTPUT_NAME sonomap CXX_VISIBILITY_PRESET hidden
                                                LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(sonomap_python PRIVATE Sonomap::core Sonomap::io Sonomap::map
                                             Sonomap::perception Sonomap::acoustics
                                             Sonomap::simulation Sonomap::pipeline)
sonomap_target_defaults(sonomap_python)
# The static libraries go into a shared object.
foreach(module core io perception map acoustics simulation export render pipeline)
  if(TARGET sonomap_${module})
    set_target_properties(sonomap_${module} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
endforeach()
add_custom_command(TARGET sonomap_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/sonomap.pyi
          ${CMAKE_CURRENT_BINARY_DIR}/sonomap.pyi)

if(SONOMAP_BUILD_TESTS)
  add_test(NAME Python.Module
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.Module PROPERTIES LABELS python TIMEOUT 900
    ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};SONOMAP_CLI=$<TARGET_FILE:sonomap>;SONOMAP_SHARED=${PROJECT_SOURCE_DIR}/../shared")
endif()

# `cmake --install`: the module and its stub into <prefix>/lib/python3.X/dist-packages (on
# sys.path for /usr/local on Debian; for another prefix add it to PYTHONPATH). The module then
# reads <prefix>/share/sonomap.
set(SONOMAP_PYTHON_INSTALL_DIR
    ${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages
    CACHE STRING "Where cmake --install puts the sonomap Python module (relative to the prefix)")
install(TARGETS sonomap_python LIBRARY DESTINATION ${SONOMAP_PYTHON_INSTALL_DIR})
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/sonomap.pyi DESTINATION ${SONOMAP_PYTHON_INSTALL_DIR})
