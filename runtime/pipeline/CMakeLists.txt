mrfs_module(pipeline
  SOURCES play.cpp mr_stack.cpp mixing.cpp display_run.cpp record.cpp frame_pipeline.cpp
    capture_sources.cpp capture_thread.cpp
  DEPS mrfs_render mrfs_rig mrfs_display mrfs_motion
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
