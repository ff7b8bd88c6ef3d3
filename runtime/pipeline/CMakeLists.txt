mrfs_module(pipeline
  SOURCES play.cpp render_eval.cpp
  DEPS mrfs_render mrfs_rig
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
