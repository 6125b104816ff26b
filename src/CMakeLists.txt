# One folder per module; each defines the target Sonomap::<module> (see cmake/SonomapWarnings.cmake).
add_subdirectory(core)
# Order matters: a module comes after the modules it depends on.
foreach(module io perception map acoustics simulation export render pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
