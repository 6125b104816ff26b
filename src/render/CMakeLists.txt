sonomap_module(render
  SOURCES camera.cpp map_view.cpp annotate.cpp figures.cpp
  DEPS Sonomap::core Sonomap::map Sonomap::perception
  PRIVATE_DEPS Sonomap::opencv_core Sonomap::opencv_imgproc Sonomap::opencv_imgcodecs)
