mrfs_module(pipeline
  SOURCES play.cpp render_eval.cpp mr_stack.cpp mixing.cpp mix_eval.cpp display_eval.cpp display_run.cpp record.cpp capture_bench.cpp
    motion_eval.cpp
  DEPS mrfs_render mrfs_rig mrfs_display mrfs_motion
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
