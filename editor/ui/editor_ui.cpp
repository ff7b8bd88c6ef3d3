#include "editor/ui/editor_ui.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <GLFW/glfw3.h>  // key codes: ImGui 1.86 indexes its keys with the platform's
#include <glm/gtc/quaternion.hpp>
#include <imgui.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/scene/components.h"
#include "runtime/pipeline/bundle.h"

namespace mrfs::editor {
namespace fs = std::filesystem;
using core::Entity;

namespace {
constexpr ImGuiWindowFlags pane_flags = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                                        ImGuiWindowFlags_NoCollapse |
                                        ImGuiWindowFlags_NoSavedSettings |
                                        ImGuiWindowFlags_NoBringToFrontOnFocus;

void place(PixelRect r) {
  ImGui::SetNextWindowPos(ImVec2(float(r.x), float(r.y)));
  ImGui::SetNextWindowSize(ImVec2(float(r.width), float(r.height)));
}

Entity parent_of(core::Registry& r, Entity e) {
  const auto* t = r.try_get<scene::Transform>(e);
  return t && r.alive(t->parent) ? t->parent : core::null_entity;
}

void copy_text(char* buffer, size_t size, const std::string& text) {
  std::strncpy(buffer, text.c_str(), size - 1);
  buffer[size - 1] = '\0';
}
}  // namespace

// ---- settings ----

fs::path EditorSettings::file() {
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  const char* home = std::getenv("HOME");
  const fs::path base = xdg && *xdg ? fs::path(xdg) : fs::path(home ? home : ".") / ".config";
  return base / "mrfs-editor" / "settings.json";
}

EditorSettings EditorSettings::load() {
  EditorSettings s;
  auto text = core::read_text_file(file());
  if (!text) return s;
  const auto j = nlohmann::json::parse(text.value(), nullptr, false);
  if (j.is_object() && j.contains("deploy_target") && j["deploy_target"].is_string())
    s.deploy_target = j["deploy_target"].get<std::string>();
  return s;
}

core::Status EditorSettings::save() const {
  std::error_code ec;
  fs::create_directories(file().parent_path(), ec);
  return core::write_text_file_atomically(file(),
                                          nlohmann::json{{"deploy_target", deploy_target}}.dump(2));
}

// ---- the editor ----

EditorUi::EditorUi(Document& doc, Preview& preview, std::string device_name)
    : doc_(doc), preview_(preview), device_name_(std::move(device_name)),
      settings_(EditorSettings::load()) {
  copy_text(deploy_buffer_, sizeof deploy_buffer_, settings_.deploy_target);
}

void EditorUi::log(const std::string& line, bool error) {
  log_.emplace_back(line, error);
  if (log_.size() > 500) log_.erase(log_.begin());
}

void EditorUi::report(const core::Status& s) {
  if (!s) log(s.error().message, true);
}

std::string EditorUi::unique_name(const std::string& base) {
  if (doc_.find(base).is_null()) return base;
  for (int k = 2;; ++k)
    if (doc_.find(base + " " + std::to_string(k)).is_null()) return base + " " + std::to_string(k);
}

void EditorUi::remember_rect(const std::string& key) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  item_rects_[key] = {int(a.x), int(a.y), int(b.x - a.x), int(b.y - a.y)};
}

void EditorUi::request_quit() {
  if (!doc_.dirty()) {
    quit_confirmed_ = true;
    return;
  }
  quit_asked_ = true;
}

void EditorUi::offer_recovery(const fs::path& scene_file) { recoverable_ = scene_file; }

void EditorUi::dropped(const std::vector<std::string>& paths) {
  for (const std::string& p : paths) {
    const std::string ext = fs::path(p).extension().string();
    if (ext != ".gltf" && ext != ".glb") {
      log(p + ": only glTF (.gltf, .glb) files are imported", true);
      continue;
    }
    auto e = doc_.import_model(p);
    if (e) log("imported " + p);
    else log(e.error().message, true);
  }
}

PixelRect EditorUi::build(double frame_ms, double preview_ms) {
  item_rects_.clear();
  const ImVec2 size = ImGui::GetIO().DisplaySize;
  const int W = int(size.x), H = int(size.y);
  menu_bar();
  const int top = int(ImGui::GetFrameHeight()), status = int(ImGui::GetFrameHeight()) + 4;
  const int body = std::max(0, H - top - status);
  const int upper = body * 7 / 10, lower = body - upper;
  const int left = W / 5, right = W / 4, middle = W - left - right;
  hierarchy_pane({0, top, left, upper});
  const PixelRect picture = viewport_pane({left, top, middle, upper});
  inspector_pane({left + middle, top, right, upper});
  assets_pane({0, top + upper, W / 4, lower});
  timeline_pane({W / 4, top + upper, W * 7 / 20, lower});
  log_pane({W / 4 + W * 7 / 20, top + upper, W - W / 4 - W * 7 / 20, lower});
  finish_deploy();
  status_bar({0, H - status, W, status}, frame_ms, preview_ms);
  dialogs();
  return picture;
}

void EditorUi::menu_bar() {
  if (!ImGui::BeginMainMenuBar()) return;
  if (ImGui::BeginMenu("File")) {
    if (ImGui::MenuItem("New")) doc_.new_scene(doc_.scene().folder);
    if (ImGui::MenuItem("Open...")) open_dialog_ = true;
    if (ImGui::MenuItem("Save", "Ctrl+S")) report(doc_.path().empty() ? core::ok_status() : doc_.save());
    if (ImGui::MenuItem("Save as...")) save_as_dialog_ = true;
    if (ImGui::MenuItem("Deploy...")) deploy_dialog_ = true;
    ImGui::Separator();
    if (ImGui::MenuItem("Quit", "Ctrl+Q")) request_quit();
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("Edit")) {
    if (ImGui::MenuItem("Undo", "Ctrl+Z", false, doc_.can_undo())) report(doc_.undo());
    if (ImGui::MenuItem("Redo", "Ctrl+Y", false, doc_.can_redo())) report(doc_.redo());
    const bool selected = !doc_.selected().is_null();
    if (ImGui::MenuItem("Duplicate", "Ctrl+D", false, selected)) {
      if (auto e = doc_.duplicate_selected(); !e) log(e.error().message, true);
    }
    if (ImGui::MenuItem("Delete", "Delete", false, selected)) report(doc_.delete_selected());
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("Create")) {
    for (EntityTemplate t : {EntityTemplate::empty, EntityTemplate::mesh, EntityTemplate::phantom_box,
                             EntityTemplate::phantom_plane, EntityTemplate::rig_cameras,
                             EntityTemplate::display, EntityTemplate::capture_background})
      if (ImGui::MenuItem(entity_template_name(t))) {
        if (auto e = doc_.add_entity(unique_name(entity_template_name(t)), t); !e)
          log(e.error().message, true);
      }
    ImGui::EndMenu();
  }
  ImGui::EndMainMenuBar();
}

void EditorUi::shortcuts(const std::vector<platform::Window::KeyPress>& presses) {
  if (ImGui::GetIO().WantTextInput) return;  // typing in a field
  for (const auto& p : presses) {
    const bool ctrl = p.mods & GLFW_MOD_CONTROL;
    if (ctrl && p.key == GLFW_KEY_S && !doc_.path().empty()) {
      report(doc_.save());
      if (!doc_.dirty()) log("saved " + doc_.path().string());
    } else if (ctrl && p.key == GLFW_KEY_Z && doc_.can_undo()) {
      report(doc_.undo());
    } else if (ctrl && p.key == GLFW_KEY_Y && doc_.can_redo()) {
      report(doc_.redo());
    } else if (ctrl && p.key == GLFW_KEY_D && !doc_.selected().is_null()) {
      if (auto e = doc_.duplicate_selected(); !e) log(e.error().message, true);
    } else if (ctrl && p.key == GLFW_KEY_Q) {
      request_quit();
    } else if (!ctrl && p.key == GLFW_KEY_DELETE && !doc_.selected().is_null()) {
      report(doc_.delete_selected());
    } else if (!ctrl && p.key == GLFW_KEY_F && !doc_.selected().is_null()) {
      preview_.set_view(ViewMode::free);  // frame the selection in the free camera
      preview_.frame_entity(doc_, doc_.selected());
    } else if (!ctrl && preview_.view() == ViewMode::free &&
               (p.key == GLFW_KEY_W || p.key == GLFW_KEY_E || p.key == GLFW_KEY_R)) {
      preview_.set_gizmo_mode(p.key == GLFW_KEY_W   ? GizmoMode::translate
                              : p.key == GLFW_KEY_E ? GizmoMode::rotate
                                                    : GizmoMode::scale);
    }
  }
}

// ---- hierarchy ----

void EditorUi::hierarchy_node(Entity e, const std::vector<Entity>& all) {
  auto& r = doc_.scene().registry;
  std::vector<Entity> children;
  for (Entity c : all)
    if (parent_of(r, c) == e) children.push_back(c);
  ImGuiTreeNodeFlags flags = ImGuiTreeNodeFlags_OpenOnArrow | ImGuiTreeNodeFlags_DefaultOpen |
                             ImGuiTreeNodeFlags_SpanAvailWidth;
  if (children.empty()) flags |= ImGuiTreeNodeFlags_Leaf;
  if (doc_.selected() == e) flags |= ImGuiTreeNodeFlags_Selected;
  const std::string name = doc_.name_of(e);
  const int index = int(std::find(all.begin(), all.end(), e) - all.begin());
  const std::string label = (name.empty() ? std::string("(unnamed)") : name) + "##" +
                            std::to_string(index);
  const bool open = ImGui::TreeNodeEx(label.c_str(), flags);
  remember_rect("hierarchy/" + name);
  if (ImGui::IsItemClicked() && !ImGui::IsItemToggledOpen()) report(doc_.select(e));
  if (ImGui::BeginDragDropSource()) {  // drag onto another entity: it becomes the parent
    ImGui::SetDragDropPayload("mrfs-entity", &index, sizeof index);
    ImGui::TextUnformatted(name.c_str());
    ImGui::EndDragDropSource();
  }
  if (ImGui::BeginDragDropTarget()) {
    if (const ImGuiPayload* p = ImGui::AcceptDragDropPayload("mrfs-entity")) {
      const int dragged = *static_cast<const int*>(p->Data);
      if (dragged >= 0 && size_t(dragged) < all.size()) report(doc_.reparent(all[size_t(dragged)], e));
    }
    ImGui::EndDragDropTarget();
  }
  if (open) {
    for (Entity c : children) hierarchy_node(c, all);
    ImGui::TreePop();
  }
}

void EditorUi::hierarchy_pane(PixelRect area) {
  place(area);
  ImGui::Begin("Hierarchy", nullptr, pane_flags);
  auto& r = doc_.scene().registry;
  const std::vector<Entity> all = r.entities();
  for (Entity e : all)
    if (parent_of(r, e).is_null()) hierarchy_node(e, all);
  // Dropped on the empty space below the tree: back to the root.
  ImGui::Dummy(ImGui::GetContentRegionAvail());
  if (ImGui::BeginDragDropTarget()) {
    if (const ImGuiPayload* p = ImGui::AcceptDragDropPayload("mrfs-entity")) {
      const int dragged = *static_cast<const int*>(p->Data);
      if (dragged >= 0 && size_t(dragged) < all.size())
        report(doc_.reparent(all[size_t(dragged)], core::null_entity));
    }
    ImGui::EndDragDropTarget();
  }
  ImGui::End();
}

// ---- viewport ----

PixelRect EditorUi::viewport_pane(PixelRect area) {
  place(area);
  ImGui::Begin("Viewport", nullptr, pane_flags | ImGuiWindowFlags_NoBackground);
  const char* views[] = {"left camera", "right camera", "headset", "real depth", "free camera"};
  int view = int(preview_.view());
  ImGui::SetNextItemWidth(130);
  if (ImGui::Combo("view", &view, views, 5)) preview_.set_view(ViewMode(view));
  // The preview holds the focus (a script may set it too); the widgets show and change it.
  bool focus_on = preview_.focus().has_value();
  if (focus_on) focus_D_ = float(*preview_.focus());
  ImGui::SameLine();
  bool changed = ImGui::Checkbox("focus", &focus_on);
  if (focus_on) {
    ImGui::SameLine();
    ImGui::SetNextItemWidth(160);
    changed |= ImGui::SliderFloat("D##focus", &focus_D_, 0.25f, 5.0f, "%.2f D");
    remember_rect("viewport/focus");
  }
  if (changed) preview_.set_focus(focus_on ? std::optional<double>(focus_D_) : std::nullopt);
  if (preview_.view() == ViewMode::headset) {
    ImGui::SameLine();
    float error = float(preview_.settings().tracker_error_D);
    ImGui::SetNextItemWidth(120);
    if (ImGui::SliderFloat("tracker error", &error, -0.6f, 0.6f, "%.2f D"))
      preview_.settings().tracker_error_D = error;
  }
  if (preview_.view() == ViewMode::free) {
    ImGui::SameLine();
    const char* modes[] = {"move (W)", "rotate (E)", "scale (R)"};
    int mode = int(preview_.gizmo_mode());
    ImGui::SetNextItemWidth(110);
    if (ImGui::Combo("gizmo", &mode, modes, 3)) preview_.set_gizmo_mode(GizmoMode(mode));
  }
  const ImVec2 at = ImGui::GetCursorScreenPos(), room = ImGui::GetContentRegionAvail();
  if (preview_.view() != ViewMode::headset && room.x > 0 && room.y > 0) picture_input({at.x, at.y}, {room.x, room.y});
  ImGui::End();
  const PixelRect picture{int(at.x), int(at.y), int(room.x), int(room.y)};
  item_rects_["viewport/picture"] = picture;
  return picture;
}

// Mouse input over the viewport's picture: a click picks the entity under it (by the raster
// pass's entity ids); in the free view a drag on a gizmo handle edits the selection, any
// other drag orbits and the wheel moves in.
void EditorUi::picture_input(glm::vec2 at, glm::vec2 room) {
  ImGui::InvisibleButton("##picture", ImVec2(room.x, room.y));
  remember_rect("viewport/picture_input");
  // Window points to preview pixels: the picture is fitted into the pane, centred.
  const float pw = float(preview_.settings().width_px), ph = float(preview_.settings().height_px);
  const float scale = std::min(room.x / pw, room.y / ph);
  const glm::vec2 corner(at.x + 0.5f * (room.x - pw * scale), at.y + 0.5f * (room.y - ph * scale));
  const ImVec2 mouse = ImGui::GetIO().MousePos;
  const glm::vec2 at_px = (glm::vec2(mouse.x, mouse.y) - corner) / scale;
  const bool free_view = preview_.view() == ViewMode::free;
  if (const auto g = free_view ? preview_.gizmo(doc_) : std::nullopt) {  // for tests
    const char* names[] = {"gizmo/x", "gizmo/y", "gizmo/z"};
    for (int i = 0; i < 3; ++i) {
      const glm::vec2 handle = g->mode == GizmoMode::rotate && !g->ring_px[size_t(i)].empty()
                                   ? g->ring_px[size_t(i)][g->ring_px[size_t(i)].size() / 8]
                                   : g->tip_px[size_t(i)];
      const glm::vec2 p = corner + handle * scale;
      item_rects_[names[i]] = {int(p.x) - 2, int(p.y) - 2, 4, 4};
    }
  }
  if (ImGui::IsItemActivated()) {
    pressed_at_ = glm::vec2(mouse.x, mouse.y);
    gizmo_drag_ = free_view ? preview_.begin_gizmo_drag(doc_, at_px, 6.0f / scale) : std::nullopt;
    gizmo_pixels_ = glm::vec2(0.0f);
    if (gizmo_drag_) ++drag_;
  }
  if (ImGui::IsItemDeactivated() && glm::length(glm::vec2(mouse.x, mouse.y) - pressed_at_) < 3.0f &&
      !gizmo_drag_) {  // a click, not a drag
    auto picked = preview_.pick(doc_, at_px);
    if (!picked) log(picked.error().message, true);
    else if (!picked.value().is_null()) report(doc_.select(picked.value()));
  }
  if (!ImGui::IsItemActive()) gizmo_drag_.reset();
  if (free_view && ImGui::IsItemActive() && ImGui::IsMouseDragging(ImGuiMouseButton_Left)) {
    const ImVec2 d = ImGui::GetIO().MouseDelta;
    if (gizmo_drag_) {
      gizmo_pixels_ += glm::vec2(d.x, d.y) / scale;
      // Ctrl snaps: centimetres, 15 degrees, tenths of the scale.
      const float snaps[3] = {0.01f, 15.0f, 0.1f};
      report(preview_.drag_gizmo(doc_, *gizmo_drag_, gizmo_pixels_,
                                 ImGui::GetIO().KeyCtrl ? snaps[int(preview_.gizmo_mode())] : 0.0f,
                                 "gizmo#" + std::to_string(drag_)));
    } else {
      OrbitCamera& orbit = preview_.orbit();
      orbit.yaw_deg -= 0.3f * d.x;
      orbit.pitch_deg = std::clamp(orbit.pitch_deg + 0.3f * d.y, -89.0f, 89.0f);
    }
  }
  if (free_view && ImGui::IsItemHovered() && ImGui::GetIO().MouseWheel != 0.0f) {
    OrbitCamera& orbit = preview_.orbit();
    orbit.distance_m = std::clamp(orbit.distance_m * std::pow(0.9f, ImGui::GetIO().MouseWheel),
                                  0.05f, 100.0f);
  }
}

// ---- inspector ----

void EditorUi::field_widget(Entity e, const core::ComponentInfo& info, const core::FieldInfo& f) {
  void* c = info.try_get(doc_.scene().registry, e);
  const core::FieldValue value = f.get(c);
  const std::string label = f.name + "##" + info.name;
  const float lo = f.range ? float(f.range->min) : 0.0f, hi = f.range ? float(f.range->max) : 0.0f;
  // Per pixel dragged: fine enough for metres and diopters, whatever the field's range.
  const float speed = f.range ? std::clamp((hi - lo) / 1000.0f, 0.001f, 0.005f) : 0.005f;
  std::optional<core::FieldValue> changed;
  bool text_done = false;
  switch (f.kind) {
    case core::FieldKind::boolean: {
      bool v = std::get<bool>(value);
      if (ImGui::Checkbox(label.c_str(), &v)) changed = v;
      break;
    }
    case core::FieldKind::integer: {
      int v = int(std::get<int64_t>(value));
      if (ImGui::DragInt(label.c_str(), &v, 0.2f, int(lo), int(hi))) changed = int64_t(v);
      break;
    }
    case core::FieldKind::real: {
      float v = float(std::get<double>(value));
      if (ImGui::DragFloat(label.c_str(), &v, speed, lo, hi, "%.4g")) changed = double(v);
      break;
    }
    case core::FieldKind::text: {
      if (const auto kind = asset_file_of(f.asset)) {  // a picker over the project's assets
        if (ImGui::BeginCombo(("##pick" + label).c_str(), "", ImGuiComboFlags_NoPreview)) {
          for (const AssetEntry& a : assets())
            if (a.kind == *kind && ImGui::Selectable(a.path.generic_string().c_str()))
              report(doc_.set_path_field(e, info.name, f.name, a.path));
          ImGui::EndCombo();
        }
        remember_rect("inspector/" + info.name + "." + f.name + "/pick");
        ImGui::SameLine(0, 2);
        ImGui::SetNextItemWidth(ImGui::CalcItemWidth() - ImGui::GetFrameHeight() - 2);
      }
      char buffer[1024];
      copy_text(buffer, sizeof buffer, std::get<std::string>(value));
      ImGui::InputText(label.c_str(), buffer, sizeof buffer);
      if (ImGui::IsItemDeactivatedAfterEdit()) {
        changed = std::string(buffer);
        text_done = true;
      }
      break;
    }
    case core::FieldKind::vec2: {
      glm::vec2 v = std::get<glm::vec2>(value);
      if (ImGui::DragFloat2(label.c_str(), &v.x, speed, lo, hi, "%.4g")) changed = v;
      break;
    }
    case core::FieldKind::vec3: {
      glm::vec3 v = std::get<glm::vec3>(value);
      if (ImGui::DragFloat3(label.c_str(), &v.x, speed, lo, hi, "%.4g")) changed = v;
      break;
    }
    case core::FieldKind::vec4: {
      glm::vec4 v = std::get<glm::vec4>(value);
      const bool colour = f.name.find("color") != std::string::npos;
      if (colour ? ImGui::ColorEdit4(label.c_str(), &v.x)
                 : ImGui::DragFloat4(label.c_str(), &v.x, speed, lo, hi, "%.4g"))
        changed = v;
      break;
    }
    case core::FieldKind::quat: {  // edited as Euler angles in degrees
      glm::vec3 degrees = glm::degrees(glm::eulerAngles(std::get<glm::quat>(value)));
      if (ImGui::DragFloat3(label.c_str(), &degrees.x, 0.5f, -360.0f, 360.0f, "%.1f deg"))
        changed = glm::quat(glm::radians(degrees));
      break;
    }
    case core::FieldKind::enumeration: {
      int v = int(std::get<int64_t>(value));
      std::vector<const char*> names;
      for (const auto& n : f.enum_names) names.push_back(n.c_str());
      if (ImGui::Combo(label.c_str(), &v, names.data(), int(names.size()))) changed = int64_t(v);
      break;
    }
    case core::FieldKind::entity: {
      const Entity current = std::get<Entity>(value);
      const std::string shown = current.is_null() ? "(none)" : doc_.name_of(current);
      if (ImGui::BeginCombo(label.c_str(), shown.c_str())) {
        if (ImGui::Selectable("(none)", current.is_null())) changed = core::null_entity;
        for (Entity other : doc_.scene().registry.entities())
          if (other != e && ImGui::Selectable(doc_.name_of(other).c_str(), other == current))
            changed = other;
        ImGui::EndCombo();
      }
      break;
    }
  }
  remember_rect("inspector/" + info.name + "." + f.name);
  if (ImGui::IsItemActivated()) ++drag_;  // a new drag or edit: a new undo step
  if (ImGui::IsItemHovered() && !f.description.empty()) ImGui::SetTooltip("%s", f.description.c_str());
  if (changed) {
    const std::string merge = text_done ? "" : info.name + "." + f.name + "#" + std::to_string(drag_);
    report(doc_.set_field(e, info.name, f.name, *changed, merge));
  }
}

void EditorUi::inspector_pane(PixelRect area) {
  place(area);
  ImGui::Begin("Inspector", nullptr, pane_flags);
  const Entity e = doc_.selected();
  if (e.is_null() || !doc_.scene().registry.alive(e)) {
    ImGui::TextDisabled("Select an entity in the hierarchy.");
    ImGui::End();
    return;
  }
  ImGui::PushItemWidth(-90);
  std::vector<std::string> missing;
  for (const core::ComponentInfo& info : scene::component_types().components()) {
    if (!info.try_get(doc_.scene().registry, e)) {
      missing.push_back(info.name);
      continue;
    }
    const bool open = ImGui::CollapsingHeader(info.name.c_str(), ImGuiTreeNodeFlags_DefaultOpen);
    ImGui::PushID(info.name.c_str());
    if (open) {
      for (const core::FieldInfo& f : info.fields) field_widget(e, info, f);
      if (ImGui::SmallButton("reset")) report(doc_.reset_component(e, info.name));
      ImGui::SameLine();
      if (ImGui::SmallButton("remove")) report(doc_.remove_component(e, info.name));
    }
    ImGui::PopID();
    if (!doc_.scene().registry.alive(e)) break;
  }
  ImGui::PopItemWidth();
  if (!missing.empty() && ImGui::BeginCombo("##add", "add component")) {
    for (const std::string& name : missing)
      if (ImGui::Selectable(name.c_str())) report(doc_.add_component(e, name));
    ImGui::EndCombo();
  }
  ImGui::End();
}

// ---- bottom strip ----

// The assets under assets/ and content/ (beside the current folder), listed again every two
// seconds rather than walked every frame.
const std::vector<AssetEntry>& EditorUi::assets() {
  const auto now = std::chrono::steady_clock::now();
  if (now - assets_listed_ > std::chrono::seconds(2)) {
    assets_ = list_assets({"assets", "content"});
    assets_listed_ = now;
  }
  return assets_;
}

// Models: a click puts the path in the import field, a double click imports it. Images: a
// click textures the selection. Captures: a click makes it the scene's capture background.
// Scenes: a click opens one (when nothing is unsaved).
void EditorUi::assets_pane(PixelRect area) {
  place(area);
  ImGui::Begin("Assets", nullptr, pane_flags);
  ImGui::SetNextItemWidth(-60);
  ImGui::InputText("##import", import_buffer_, sizeof import_buffer_);
  ImGui::SameLine();
  if (ImGui::Button("Import")) dropped({import_buffer_});
  const char* headers[] = {"models", "images", "captures", "scenes"};
  for (int kind = 0; kind < 4; ++kind) {
    if (!ImGui::CollapsingHeader(headers[kind], ImGuiTreeNodeFlags_DefaultOpen)) continue;
    for (const AssetEntry& a : assets()) {
      if (int(a.kind) != kind) continue;
      const std::string path = a.path.generic_string();
      if (!ImGui::Selectable(path.c_str(), false, ImGuiSelectableFlags_AllowDoubleClick)) {
        remember_rect("assets/" + path);
        continue;
      }
      remember_rect("assets/" + path);
      use_asset(a, ImGui::IsMouseDoubleClicked(ImGuiMouseButton_Left));
    }
  }
  ImGui::End();
}

void EditorUi::use_asset(const AssetEntry& a, bool double_click) {
  const Entity selected = doc_.selected();
  switch (a.kind) {
    case AssetFile::model:
      copy_text(import_buffer_, sizeof import_buffer_, a.path.generic_string());
      if (double_click) dropped({a.path.string()});
      return;
    case AssetFile::image:
      if (selected.is_null()) {
        log("select an entity to texture with " + a.path.generic_string(), true);
        return;
      }
      if (!doc_.scene().registry.has<scene::Material>(selected)) report(doc_.add_component(selected, "Material"));
      report(doc_.set_path_field(selected, "Material", "base_color_texture", a.path));
      return;
    case AssetFile::capture: {
      Entity background;
      doc_.scene().registry.view<scene::CaptureBackground>().each(
          [&](Entity e, scene::CaptureBackground&) { if (background.is_null()) background = e; });
      if (background.is_null()) {
        auto made = doc_.add_entity(unique_name("capture background"), EntityTemplate::capture_background);
        if (!made) return log(made.error().message, true);
        background = made.value();
      }
      report(doc_.set_path_field(background, "CaptureBackground", "capture", a.path));
      return;
    }
    case AssetFile::scene:
      if (doc_.dirty()) {
        log("save or undo the changes to this scene before opening " + a.path.generic_string(), true);
        return;
      }
      report(doc_.open(a.path));
      return;
  }
}

void EditorUi::advance_playback(std::chrono::steady_clock::time_point now) {
  const double dt = last_advance_ == std::chrono::steady_clock::time_point{}
                        ? 0.0
                        : std::chrono::duration<double>(now - last_advance_).count();
  last_advance_ = now;
  const rig::Capture* c = preview_.capture();
  if (!playing_ || !c || c->frames.size() < 2) return;
  played_s_ += dt * speed_;
  // Step through the frames whose timestamps the played time has reached.
  for (int steps = 0; steps < int(c->frames.size()); ++steps) {
    const size_t at = size_t(preview_.frame()), next = (at + 1) % c->frames.size();
    if (next == 0 && !loop_) {
      playing_ = false;
      return;
    }
    const double gap_s =
        next == 0 ? 1.0 / 30.0 : (c->frames[next].timestamp_ns - c->frames[at].timestamp_ns) * 1e-9;
    if (played_s_ < gap_s) return;
    played_s_ -= gap_s;
    report(preview_.seek(doc_, int(next)));
  }
}

void EditorUi::timeline_pane(PixelRect area) {
  place(area);
  ImGui::Begin("Timeline", nullptr, pane_flags);
  const rig::Capture* c = preview_.capture();
  if (!c) {
    ImGui::TextDisabled("No CaptureBackground: add one (Create > capture-background) and name a capture.");
    ImGui::End();
    return;
  }
  ImGui::Text("%s", c->folder.string().c_str());
  int frame = preview_.frame();
  ImGui::SetNextItemWidth(-1);
  if (ImGui::SliderInt("##frame", &frame, 0, int(c->frames.size()) - 1, "frame %d"))
    report(preview_.seek(doc_, frame));
  if (ImGui::Button(playing_ ? "pause" : "play")) {
    playing_ = !playing_;
    played_s_ = 0;
  }
  ImGui::SameLine();
  ImGui::Checkbox("loop", &loop_);
  ImGui::SameLine();
  ImGui::SetNextItemWidth(100);
  ImGui::SliderFloat("speed", &speed_, 0.25f, 4.0f, "%.2fx");
  ImGui::Checkbox("motion compensation", &preview_.settings().motion_compensation);
  ImGui::Text("%.3f D", c->frames[size_t(preview_.frame())].focus_D);
  ImGui::End();
}

void EditorUi::log_pane(PixelRect area) {
  place(area);
  ImGui::Begin("Log", nullptr, pane_flags);
  for (const auto& [line, error] : log_) {
    if (error) ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1.0f, 0.45f, 0.4f, 1.0f));
    ImGui::TextWrapped("%s", line.c_str());
    if (error) ImGui::PopStyleColor();
  }
  if (ImGui::GetScrollY() >= ImGui::GetScrollMaxY()) ImGui::SetScrollHereY(1.0f);
  ImGui::End();
}

void EditorUi::status_bar(PixelRect area, double frame_ms, double preview_ms) {
  place(area);
  ImGui::Begin("Status", nullptr, pane_flags | ImGuiWindowFlags_NoTitleBar);
  ImGui::Text("%s | frame %.1f ms | preview %.0f ms | %s%s", device_name_.c_str(), frame_ms,
              preview_ms, doc_.path().empty() ? "untitled" : doc_.path().string().c_str(),
              doc_.dirty() ? " *" : "");
  if (deploy_) {  // the deploy's progress, at the right of the bar
    const DeployJob::Progress p = deploy_->progress();
    ImGui::SameLine();
    ImGui::SetNextItemWidth(160);
    ImGui::ProgressBar(float(p.done), ImVec2(160, 0));
    ImGui::SameLine();
    ImGui::Text("deploy: %s", p.step.c_str());
    remember_rect("status/deploy");
  }
  ImGui::End();
}

// A finished deploy's verified result or its error, into the log.
void EditorUi::finish_deploy() {
  if (!deploy_) return;
  const auto result = deploy_->result();
  if (!result) return;
  if (result.value()) {
    log("deployed: " + result.value().value().release + " is current on " + deploy_->target() +
        ", every file verified there");
  } else {
    log("deploy failed: " + result.value().error().message, true);
  }
  deploy_.reset();
}

// ---- dialogs ----

void EditorUi::dialogs() {
  if (quit_asked_) ImGui::OpenPopup("Unsaved changes");
  if (ImGui::BeginPopupModal("Unsaved changes", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
    ImGui::Text("%s has unsaved changes.", doc_.path().empty() ? "The scene" : doc_.path().string().c_str());
    // Each button's place is remembered under dialog/<label>, for tests.
    auto button = [&](const char* label) {
      const bool clicked = ImGui::Button(label);
      remember_rect(std::string("dialog/") + label);
      return clicked;
    };
    if (!doc_.path().empty()) {
      if (button("Save and quit")) {
        report(doc_.save());
        quit_confirmed_ = !doc_.dirty();
        quit_asked_ = false;
        ImGui::CloseCurrentPopup();
      }
      ImGui::SameLine();
    }
    if (button("Quit without saving")) {
      quit_confirmed_ = true;
      quit_asked_ = false;
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (button("Cancel")) {
      quit_asked_ = false;
      ImGui::CloseCurrentPopup();
    }
    ImGui::EndPopup();
  }
  if (!recoverable_.empty()) ImGui::OpenPopup("Recover");
  if (ImGui::BeginPopupModal("Recover", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
    ImGui::Text("Unsaved changes to %s were kept before the editor stopped.", recoverable_.string().c_str());
    if (ImGui::Button("Recover them")) {
      report(doc_.recover(recoverable_));
      recoverable_.clear();
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Open the saved file")) {
      recoverable_.clear();
      ImGui::CloseCurrentPopup();
    }
    ImGui::EndPopup();
  }
  auto path_dialog = [&](bool& open, const char* title, const char* action, auto run) {
    if (open) {
      ImGui::OpenPopup(title);
      open = false;
    }
    if (ImGui::BeginPopupModal(title, nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
      ImGui::SetNextItemWidth(420);
      ImGui::InputText("##path", title == std::string("Deploy") ? deploy_buffer_ : path_buffer_,
                       sizeof path_buffer_);
      if (ImGui::Button(action)) {
        run();
        ImGui::CloseCurrentPopup();
      }
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) ImGui::CloseCurrentPopup();
      ImGui::EndPopup();
    }
  };
  path_dialog(open_dialog_, "Open", "Open", [&] { report(doc_.open(path_buffer_)); });
  path_dialog(save_as_dialog_, "Save as", "Save", [&] { report(doc_.save(fs::path(path_buffer_))); });
  path_dialog(deploy_dialog_, "Deploy", "Deploy", [&] {
    if (doc_.path().empty() || doc_.dirty()) {
      log("deploy: save the scene first", true);
      return;
    }
    if (deploy_) {
      log("deploy: one is running to " + deploy_->target() + "; wait for it", true);
      return;
    }
    settings_.deploy_target = deploy_buffer_;
    report(settings_.save());
    log("deploying " + doc_.path().string() + " to " + settings_.deploy_target + "...");
    deploy_ = std::make_unique<DeployJob>(doc_.path(), settings_.deploy_target);
  });
}

}  // namespace mrfs::editor
