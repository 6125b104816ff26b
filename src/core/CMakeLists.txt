sonomap_module(core
  SOURCES transform.cpp intrinsics.cpp category.cpp atomic_file.cpp image_header.cpp
  DEPS Eigen3::Eigen fmt::fmt Threads::Threads)
