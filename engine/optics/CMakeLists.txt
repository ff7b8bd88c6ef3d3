mrfs_module(optics SOURCES lens.cpp psf.cpp DEPS mrfs_core)
