add_executable(mrfs-editor main.cpp)
target_link_libraries(mrfs-editor PRIVATE mrfs_editor_preview)
mrfs_warnings(mrfs-editor)
