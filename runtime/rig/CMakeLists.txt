mrfs_module(rig
  SOURCES capture_folder.cpp lens_schedule.cpp scpi.cpp optotune_driver.cpp simulated_lens.cpp
  DEPS mrfs_core mrfs_image mrfs_optics mrfs_render
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
