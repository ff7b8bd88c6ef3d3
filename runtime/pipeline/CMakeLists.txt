find_package(OpenSSL REQUIRED)  # SHA-256 of bundle files
mrfs_module(pipeline
  SOURCES play.cpp mr_stack.cpp mixing.cpp display_run.cpp record.cpp frame_pipeline.cpp
    capture_sources.cpp capture_thread.cpp run_loop.cpp bundle.cpp capture_sweep.cpp
  DEPS mrfs_render mrfs_rig mrfs_display mrfs_motion
  PRIVATE_DEPS nlohmann_json::nlohmann_json OpenSSL::Crypto)
target_compile_definitions(mrfs_pipeline PRIVATE MRFS_VERSION="${PROJECT_VERSION}")
