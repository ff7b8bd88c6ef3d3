mrfs_add_shaders(mrfs_shaders raster.vert raster.frag composite.comp
  mpi_primary.comp mpi_warp.comp mpi_dilate.comp coc_filter.comp coc_filter_spans.comp mpi_row_prefix.comp ddc.comp
  accumulate.comp mpi_tile_reach.comp mpi_clear_tiles.comp layer_target.comp layer_sart.comp
  patchmatch.comp flow_concat.comp flow_remap.comp mix.comp mix_reach.comp dff_luma.comp dff_measure.comp dff_box_rows.comp dff_estimate.comp dff_edge_rows.comp dff_seed.comp
  dff_fill.comp)
