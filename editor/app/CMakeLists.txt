add_executable(mrfs-editor main.cpp)
target_link_libraries(mrfs-editor PRIVATE mrfs_editor_ui nlohmann_json::nlohmann_json)
mrfs_warnings(mrfs-editor)
