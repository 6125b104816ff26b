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
option(SONOMAP_BUILD_APPS "Build the sonomap command-line tool (needs CLI11)" ON)
option(SONOMAP_BUILD_BENCHMARKS "Build the Google Benchmark executables in bench/" ON)
option(SONOMAP_BUILD_TESTS "Build the test suite (needs the command-line tool)" ON)
if(SONOMAP_BUILD_TESTS AND NOT SONOMAP_BUILD_APPS)
  message(FATAL_ERROR "SONOMAP_BUILD_TESTS=ON needs SONOMAP_BUILD_APPS=ON: the CLI tests run the "
                      "sonomap binary (a library-only build: -DSONOMAP_BUILD_APPS=OFF "
                      "-DSONOMAP_BUILD_TESTS=OFF -DSONOMAP_BUILD_BENCHMARKS=OFF)")
endif()
option(SONOMAP_NATIVE "Optimize for the build machine's CPU (-march=native)" OFF)
# The Python module (python/, pybind11): on by default when pybind11 and Debian's Python are found.
# Python3_EXECUTABLE is pinned to /usr/bin/python3 so a pyenv/conda python on PATH is not picked.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the sonomap module and its tests")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(Python3_FOUND AND pybind11_FOUND)
  set(SONOMAP_PYTHON_DEFAULT ON)
else()
  set(SONOMAP_PYTHON_DEFAULT OFF)
  message(STATUS "sonomap: pybind11 or Python 3 development files not found: the Python module is off "
                 "(apt-get install pybind11-dev python3-dev)")
endif()
option(SONOMAP_PYTHON "Build the sonomap Python module (pybind11)" ${SONOMAP_PYTHON_DEFAULT})
if(SONOMAP_PYTHON AND NOT (Python3_FOUND AND pybind11_FOUND))
  message(FATAL_ERROR "SONOMAP_PYTHON=ON needs pybind11 (pybind11-dev) and Python 3 headers (python3-dev)")
endif()
# The ROS 1 node (apps/sonomap_ros): on by default when Debian's ROS 1 development packages are
# found through pkg-config (scripts/setup installs them).
find_package(PkgConfig QUIET)
set(SONOMAP_ROS_PACKAGES roscpp tf2_ros sensor_msgs visualization_msgs std_msgs std_srvs
                         geometry_msgs message_filters)
if(PkgConfig_FOUND)
  pkg_check_modules(SONOMAP_ROS_DEPS QUIET IMPORTED_TARGET ${SONOMAP_ROS_PACKAGES})
endif()
if(SONOMAP_ROS_DEPS_FOUND)
  set(SONOMAP_ROS_DEFAULT ON)
else()
  set(SONOMAP_ROS_DEFAULT OFF)
  message(STATUS "sonomap: ROS 1 development packages not found: the ROS node is off "
                 "(apt-get install libroscpp-dev libtf2-ros-dev libsensor-msgs-dev ...; scripts/setup)")
endif()
option(SONOMAP_ROS "Build the ROS 1 node sonomap_ros (Debian's libroscpp-dev and messages)"
       ${SONOMAP_ROS_DEFAULT})
if(SONOMAP_ROS AND NOT SONOMAP_ROS_DEPS_FOUND)
  message(FATAL_ERROR "SONOMAP_ROS=ON needs the ROS 1 packages ${SONOMAP_ROS_PACKAGES} (pkg-config)")
endif()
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
if(SONOMAP_BUILD_APPS)
  find_package(CLI11 REQUIRED)
endif()
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)

# liboctomap ships no imported target; wrap its variables once.
add_library(sonomap_octomap INTERFACE)
target_include_directories(sonomap_octomap SYSTEM INTERFACE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(sonomap_octomap INTERFACE ${OCTOMAP_LIBRARIES})
add_library(Sonomap::octomap ALIAS sonomap_octomap)

# The data folder the project owns (material DB, label maps, model manifests); installed to
# <prefix>/share/sonomap (cmake/SonomapInstall.cmake).
set(SONOMAP_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
include(GNUInstallDirs)

add_subdirectory(src)
if(SONOMAP_BUILD_APPS)
  add_subdirectory(apps/sonomap)
endif()
if(SONOMAP_ROS)
  add_subdirectory(apps/sonomap_ros)
endif()
if(SONOMAP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
include(SonomapInstall)

if(SONOMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SONOMAP_PYTHON)
  add_subdirectory(python)
endif()
if(SONOMAP_BUILD_TESTS OR SONOMAP_FUZZ)
  add_subdirectory(fuzz)
endif()
