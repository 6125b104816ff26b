find_package(GTest REQUIRED)
include(GoogleTest)

# Support code for tests: locating ../shared, synthetic scenes, oracles.
add_library(sonomap_test_support support/shared_data.cpp)
target_include_directories(sonomap_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sonomap_test_support PUBLIC Sonomap::core GTest::gtest)
target_compile_definitions(sonomap_test_support PUBLIC
  SONOMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SONOMAP_DATA_DIR="${SONOMAP_DATA_DIR}")
sonomap_target_defaults(sonomap_test_support)

# sonomap_add_gtest(<name> SOURCES ... DEPS ... [LABELS ...]): one GoogleTest binary, registered with ctest.
function(sonomap_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} sonomap_test_support GTest::gtest_main GTest::gmock)
  sonomap_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

foreach(dir unit/core unit/io unit/perception unit/map unit/acoustics unit/simulation unit/export unit/pipeline unit/render
            integration cli models)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# The web viewer (label web): sonomap view over HTTP, the three.js viewer in headless Chromium.
add_subdirectory(web)

# The installed package: `cmake --install` into a temporary prefix, then a project outside the tree
# builds and runs against it with find_package(sonomap) (the same compiler and sanitizer flags).
add_test(NAME Package.InstallAndConsume
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/test_install.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CXX_COMPILER} "${CMAKE_CXX_FLAGS}")
set_tests_properties(Package.InstallAndConsume PROPERTIES LABELS package TIMEOUT 600)

# The ROS 1 node against a real rosmaster and rospy publishers (docs/ros.md).
if(SONOMAP_ROS)
  add_test(NAME Ros.Node
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/ros)
  set_tests_properties(Ros.Node PROPERTIES LABELS ros TIMEOUT 900
    ENVIRONMENT "SONOMAP_ROS_NODE=$<TARGET_FILE:sonomap_ros>;SONOMAP_CLI=$<TARGET_FILE:sonomap>")
endif()
