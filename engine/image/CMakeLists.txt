mrfs_module(image
  SOURCES image.cpp samples.cpp png_io.cpp exr_io.cpp metrics.cpp plot.cpp
  DEPS mrfs_core
  PRIVATE_DEPS OpenEXR::OpenEXR PkgConfig::STB)
