// The editor's panes (Dear ImGui 1.86, no docking: a fixed layout that follows the window's
// size): menu bar, hierarchy, viewport, inspector, and a bottom strip with assets, timeline and
// log; a status bar with the device and frame times. Every action goes through the Document
// (undoable) or the Preview (what the viewport shows).
#pragma once

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "editor/document/asset_list.h"
#include "editor/document/deploy_job.h"
#include "editor/document/document.h"
#include "editor/preview/preview.h"
#include "editor/ui/ui_renderer.h"
#include "engine/platform/window.h"

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace mrfs::editor {

struct EditorSettings {
  std::string deploy_target;  // remembered between sessions
  // Where they are kept: $XDG_CONFIG_HOME/mrfs-editor/settings.json (or ~/.config/...).
  static std::filesystem::path file();
  static EditorSettings load();
  core::Status save() const;
};

class EditorUi {
 public:
  EditorUi(Document& doc, Preview& preview, std::string device_name);

  // Builds this frame's UI (between UiRenderer::new_frame and draw); returns where the
  // viewport's picture goes, in window pixels.
  PixelRect build(double frame_ms, double preview_ms);
  // Keyboard shortcuts pressed since the last frame (GLFW key codes and modifier bits).
  void shortcuts(const std::vector<platform::Window::KeyPress>& presses);
  // The window's close button or Ctrl+Q: asks first when there are unsaved changes.
  void request_quit();
  bool quit_confirmed() const { return quit_confirmed_; }
  // Asks whether to recover the autosave found beside the scene (at start).
  void offer_recovery(const std::filesystem::path& scene_file);
  void log(const std::string& line, bool error = false);
  // Files dropped on the window: glTF/GLB files are imported.
  void dropped(const std::vector<std::string>& paths);
  // Where each hierarchy row ("hierarchy/<name>") and inspector field ("inspector/<C>.<f>") was
  // drawn this frame (window pixels): for tests that drive the UI with real input events.
  const std::map<std::string, PixelRect>& item_rects() const { return item_rects_; }
  // Advances a playing capture by the wall time since the last call, at the frames' pace.
  void advance_playback(std::chrono::steady_clock::time_point now);

 private:
  void menu_bar();
  void hierarchy_pane(PixelRect area);
  void hierarchy_node(core::Entity e, const std::vector<core::Entity>& all);
  PixelRect viewport_pane(PixelRect area);
  void inspector_pane(PixelRect area);
  void picture_input(glm::vec2 at, glm::vec2 room);  // the picture's corner and size
  void field_widget(core::Entity e, const core::ComponentInfo& info, const core::FieldInfo& f);
  void assets_pane(PixelRect area);
  const std::vector<AssetEntry>& assets();
  void use_asset(const AssetEntry& a, bool double_click);
  void timeline_pane(PixelRect area);
  void log_pane(PixelRect area);
  void status_bar(PixelRect area, double frame_ms, double preview_ms);
  void dialogs();
  void finish_deploy();
  void report(const core::Status& s);
  std::string unique_name(const std::string& base);
  void remember_rect(const std::string& key);

  Document& doc_;
  Preview& preview_;
  std::string device_name_;
  EditorSettings settings_;
  std::vector<std::pair<std::string, bool>> log_;  // line, is an error
  std::map<std::string, PixelRect> item_rects_;
  int drag_ = 0;  // counts drags: one drag of a field is one undo step
  float focus_D_ = 1.5f;  // the slider's value while the focus preview is off
  std::optional<Preview::GizmoDrag> gizmo_drag_;  // of the handle being dragged
  glm::vec2 gizmo_pixels_{0.0f};  // dragged since the drag began, in preview pixels
  glm::vec2 pressed_at_{0.0f};     // where the mouse went down on the picture (window points)
  bool playing_ = false, loop_ = true;
  float speed_ = 1.0f;
  double played_s_ = 0;  // capture time played since the shown frame
  std::chrono::steady_clock::time_point last_advance_{};
  bool quit_asked_ = false, quit_confirmed_ = false;
  std::filesystem::path recoverable_;
  bool open_dialog_ = false, save_as_dialog_ = false, deploy_dialog_ = false;
  char path_buffer_[1024] = {};
  char import_buffer_[1024] = {};
  char deploy_buffer_[1024] = {};
  std::vector<AssetEntry> assets_;
  std::chrono::steady_clock::time_point assets_listed_{};
  std::unique_ptr<DeployJob> deploy_;  // the deploy running, if one is
};

}  // namespace mrfs::editor
