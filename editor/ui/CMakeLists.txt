# The editor's panes: Dear ImGui 1.86 (Debian's static libimgui with its GLFW and Vulkan
# backends) drawn into a platform window.
find_package(glfw3 3.3 CONFIG REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
mrfs_module(editor_ui
  SOURCES ui_renderer.cpp editor_ui.cpp
  DEPS mrfs_editor_preview mrfs_platform
  PRIVATE_DEPS PkgConfig::IMGUI glfw Vulkan::Vulkan nlohmann_json::nlohmann_json)
