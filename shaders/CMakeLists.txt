mrfs_add_shaders(mrfs_shaders raster.vert raster.frag composite.comp)
