# A project outside the sonomap tree that uses the installed package: what a robot program does.
cmake_minimum_required(VERSION 3.25)
project(sonomap_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(sonomap 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE sonomap::map sonomap::perception sonomap::acoustics
                                       sonomap::pipeline)
target_compile_definitions(consumer PRIVATE CONSUMER_DATA_DIR="${sonomap_DATA_DIR}")
