mrfs_module(pipeline
  SOURCES play.cpp
  DEPS mrfs_render mrfs_rig
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
