mrfs_module(optics SOURCES lens.cpp psf.cpp perceived.cpp DEPS mrfs_core)
