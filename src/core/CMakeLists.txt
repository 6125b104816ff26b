sonomap_module(core
  SOURCES transform.cpp intrinsics.cpp category.cpp atomic_file.cpp image_header.cpp data_dir.cpp
  DEPS Eigen3::Eigen fmt::fmt Threads::Threads)

# builtinDataDir(): the build tree's definition (the source data/). An installed package defines
# it in the consumer's build instead, from where find_package found it (sonomapConfig.cmake), so
# the package can be installed or moved to any prefix.
add_library(sonomap_data_location_build STATIC data_location.cpp)
target_compile_definitions(sonomap_data_location_build PRIVATE
  SONOMAP_BUILTIN_DATA_DIR="${SONOMAP_DATA_DIR}")
target_include_directories(sonomap_data_location_build PRIVATE ${PROJECT_SOURCE_DIR}/include)
set_target_properties(sonomap_data_location_build PROPERTIES POSITION_INDEPENDENT_CODE ON)
sonomap_target_defaults(sonomap_data_location_build)
target_link_libraries(sonomap_core PUBLIC $<BUILD_INTERFACE:sonomap_data_location_build>
                                          $<INSTALL_INTERFACE:sonomap::data_location>)
