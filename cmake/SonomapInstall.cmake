# `cmake --install`: the module libraries, their headers, the data files and a CMake package, so
# that another project can `find_package(sonomap)` and link `sonomap::map`, `sonomap::pipeline`, ...
include(CMakePackageConfigHelpers)

set(SONOMAP_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/sonomap)
set(SONOMAP_INSTALLED_MODULES)
foreach(module core io perception map acoustics simulation export pipeline render)
  if(TARGET sonomap_${module})
    set_target_properties(sonomap_${module} PROPERTIES EXPORT_NAME ${module})
    target_include_directories(sonomap_${module} PUBLIC
                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    list(APPEND SONOMAP_INSTALLED_MODULES sonomap_${module})
  endif()
endforeach()
# The static libraries' private dependencies travel with them (LINK_ONLY); the OctoMap wrapper
# is one of them.
set_target_properties(sonomap_octomap PROPERTIES EXPORT_NAME octomap)

install(TARGETS ${SONOMAP_INSTALLED_MODULES} sonomap_octomap
        EXPORT sonomapTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/sonomap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${SONOMAP_DATA_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sonomap)
install(EXPORT sonomapTargets NAMESPACE sonomap:: DESTINATION ${SONOMAP_INSTALL_CMAKEDIR})

set(SONOMAP_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/sonomap)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/sonomapConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/sonomapConfig.cmake
                              INSTALL_DESTINATION ${SONOMAP_INSTALL_CMAKEDIR}
                              PATH_VARS SONOMAP_INSTALL_DATADIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/sonomapConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/sonomapConfig.cmake
              ${PROJECT_BINARY_DIR}/sonomapConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/SonomapOpenCV.cmake
              ${PROJECT_SOURCE_DIR}/src/core/data_location.cpp
        DESTINATION ${SONOMAP_INSTALL_CMAKEDIR})

if(TARGET sonomap)
  install(TARGETS sonomap RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
