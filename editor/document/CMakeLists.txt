# The editor's document model and scripts: no window, no ImGui (tested headless).
mrfs_module(editor_document
  SOURCES document.cpp script.cpp deploy_job.cpp asset_list.cpp
  DEPS mrfs_core mrfs_scene mrfs_pipeline
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
