cmake_minimum_required(VERSION 3.25)
project(sonomap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  # Only a default: a user's choice is never overridden.
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SONOMAP_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(SONOMAP_BUILD_TESTS "Build the test suite" ON)
option(SONOMAP_NATIVE "Optimize for the build machine's CPU (-march=native)" OFF)
option(SONOMAP_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; instruments everything with ASan+UBSan)" OFF)
if(SONOMAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SONOMAP_FUZZ=ON needs clang (CXX=clang++); scripts/fuzz-smoke sets it up")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SonomapWarnings)
include(SonomapOpenCV)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(octomap REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)

# liboctomap ships no imported target; wrap its variables once.
add_library(sonomap_octomap INTERFACE)
target_include_directories(sonomap_octomap SYSTEM INTERFACE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(sonomap_octomap INTERFACE ${OCTOMAP_LIBRARIES})
add_library(Sonomap::octomap ALIAS sonomap_octomap)

# The data folder the project owns (material DB, label maps, model manifests).
set(SONOMAP_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

add_subdirectory(src)
add_subdirectory(apps/sonomap)
add_subdirectory(bench)

if(SONOMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SONOMAP_BUILD_TESTS OR SONOMAP_FUZZ)
  add_subdirectory(fuzz)
endif()
