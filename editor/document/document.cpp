#include "editor/document/document.h"

#include <algorithm>
#include <functional>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/scene/components.h"
#include "engine/scene/gltf_loader.h"
#include "engine/scene/scene_file.h"

namespace mrfs::editor {
namespace fs = std::filesystem;
using core::Entity;
using core::make_error;

namespace {
const std::vector<std::pair<EntityTemplate, const char*>> template_names = {
    {EntityTemplate::empty, "empty"},
    {EntityTemplate::mesh, "mesh"},
    {EntityTemplate::phantom_box, "phantom-box"},
    {EntityTemplate::phantom_plane, "phantom-plane"},
    {EntityTemplate::rig_cameras, "rig-cameras"},
    {EntityTemplate::display, "display"},
    {EntityTemplate::capture_background, "capture-background"},
};

Entity parent_of(core::Registry& r, Entity e) {
  const auto* t = r.try_get<scene::Transform>(e);
  return t ? t->parent : core::null_entity;
}

// e and every entity below it, parents before children.
std::vector<Entity> subtree(core::Registry& r, Entity root) {
  std::vector<Entity> out = {root};
  for (size_t i = 0; i < out.size(); ++i)
    for (Entity e : r.entities())
      if (parent_of(r, e) == out[i]) out.push_back(e);
  return out;
}

// Copies every reflected component of `from` onto `to` (which has none of them).
void copy_components(core::Registry& r, Entity from, Entity to) {
  for (const core::ComponentInfo& info : scene::component_types().components()) {
    const void* src = info.try_get(r, from);
    if (!src) continue;
    void* dst = info.emplace_default(r, to);
    src = info.try_get(r, from);  // the pool may have moved when it grew
    for (const core::FieldInfo& f : info.fields) f.set(dst, f.get(src));
  }
}

core::Result<const core::ComponentInfo*> component_info(const std::string& name) {
  const core::ComponentInfo* info = scene::component_types().find(name);
  if (info) return info;
  std::string names;
  for (const auto& c : scene::component_types().components())
    names += (names.empty() ? "" : ", ") + c.name;
  return make_error("no component '" + name + "' (there are " + names + ")");
}
}  // namespace

core::Result<EntityTemplate> parse_entity_template(const std::string& name) {
  std::string names;
  for (const auto& [t, n] : template_names) {
    if (name == n) return t;
    names += (names.empty() ? "" : ", ") + std::string(n);
  }
  return make_error("no entity template '" + name + "' (there are " + names + ")");
}

const char* entity_template_name(EntityTemplate t) {
  for (const auto& [tt, n] : template_names)
    if (tt == t) return n;
  return "?";
}

Document::Document(fs::path folder) { new_scene(std::move(folder)); }

// ---- files ----

void Document::new_scene(fs::path folder) {
  scene_ = scene::Scene{};
  scene_.folder = std::move(folder);
  ++revision_;
  path_.clear();
  saved_text_ = text();
  selected_ = core::null_entity;
  undo_.clear();
  redo_.clear();
}

core::Status Document::open(const fs::path& path) {
  auto loaded = scene::load_scene(path);
  if (!loaded) return loaded.error();
  scene_ = std::move(loaded.value());
  ++revision_;
  path_ = path;
  saved_text_ = text();
  selected_ = core::null_entity;
  undo_.clear();
  redo_.clear();
  return core::ok_status();
}

core::Status Document::save(std::optional<fs::path> path) {
  const fs::path target = path ? *path : path_;
  if (target.empty()) return make_error("this scene has no file yet: save it with a path");
  const fs::path folder = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    return make_error(target.string() + ": the folder " + folder.string() + " does not exist");
  // Saved elsewhere, the scene's relative paths are rewritten to reach the same files.
  const fs::path old_folder = scene_.folder;
  const std::string before = text();
  scene::move_scene_folder(scene_, folder);
  ++revision_;
  if (auto s = scene::save_scene(target, scene_); !s) {
    scene_.folder = old_folder;  // the old paths back; the old file is untouched
    (void)load_text(before);
    return s;
  }
  if (!path_.empty() && target != path_) fs::remove(autosave_path(), ec);
  path_ = target;
  saved_text_ = text();
  fs::remove(autosave_path(), ec);
  return core::ok_status();
}

const std::string& Document::text() {
  if (text_revision_ != revision_) {
    text_ = scene::scene_to_json(scene_);
    text_revision_ = revision_;
  }
  return text_;
}

core::Status Document::load_text(const std::string& text) {
  const int selected = file_index(selected_);
  auto loaded = scene::scene_from_json(text, path_.empty() ? "untitled scene" : path_.string(),
                                       scene_.folder);
  if (!loaded) return loaded.error();
  scene_ = std::move(loaded.value());
  ++revision_;
  selected_ = entity_at(selected);
  return core::ok_status();
}

// ---- autosave ----

fs::path Document::autosave_path() const {
  if (path_.empty()) return scene_.folder / "untitled.mrscene.autosave";
  return fs::path(path_.string() + ".autosave");
}

core::Result<bool> Document::autosave_if_due(std::chrono::steady_clock::time_point now,
                                             std::chrono::seconds interval) {
  std::error_code ec;
  if (!dirty()) {
    fs::remove(autosave_path(), ec);
    return false;
  }
  if (last_autosave_ != std::chrono::steady_clock::time_point{} && now - last_autosave_ < interval)
    return false;
  if (auto s = core::write_text_file_atomically(autosave_path(), text()); !s) return s.error();
  last_autosave_ = now;
  return true;
}

std::optional<fs::path> Document::recoverable_autosave(const fs::path& scene_file) {
  const fs::path autosave = scene_file.string() + ".autosave";
  std::error_code ec;
  if (!fs::exists(autosave, ec)) return std::nullopt;
  if (fs::exists(scene_file, ec) &&
      fs::last_write_time(autosave, ec) < fs::last_write_time(scene_file, ec))
    return std::nullopt;  // saved after the autosave: nothing was lost
  return autosave;
}

core::Status Document::recover(const fs::path& scene_file) {
  const auto autosave = recoverable_autosave(scene_file);
  if (!autosave) return make_error(scene_file.string() + ": no autosave to recover");
  auto text = core::read_text_file(*autosave);
  if (!text) return text.error();
  // The autosave must be a scene before anything changes.
  if (auto check = scene::scene_from_json(text.value(), autosave->string(),
                                          scene_file.parent_path());
      !check)
    return check.error();
  if (core::path_exists(scene_file)) {
    if (auto s = open(scene_file); !s) return s;
  } else {
    new_scene(scene_file.parent_path());
    path_ = scene_file;
  }
  return edit("recover unsaved changes", "", [&] { return load_text(text.value()); });
}

// ---- selection ----

core::Status Document::check_alive(Entity e) const {
  if (e.is_null() || !scene_.registry.alive(e)) return make_error("no such entity");
  return core::ok_status();
}

core::Status Document::select(Entity e) {
  if (auto s = check_alive(e); !s) return s;
  selected_ = e;
  return core::ok_status();
}

core::Status Document::select_by_name(const std::string& name) {
  const Entity e = find(name);
  if (e.is_null()) return make_error("no entity named '" + name + "'");
  selected_ = e;
  return core::ok_status();
}

Entity Document::find(const std::string& name) {
  for (Entity e : scene_.registry.entities()) {
    const auto* n = scene_.registry.try_get<scene::Name>(e);
    if (n && n->value == name) return e;
  }
  return core::null_entity;
}

std::string Document::name_of(Entity e) {
  const auto* n = check_alive(e) ? scene_.registry.try_get<scene::Name>(e) : nullptr;
  return n ? n->value : "";
}

int Document::file_index(Entity e) {
  const auto all = scene_.registry.entities();
  const auto it = std::find(all.begin(), all.end(), e);
  return it == all.end() ? -1 : int(it - all.begin());
}

Entity Document::entity_at(int index) {
  const auto all = scene_.registry.entities();
  return index >= 0 && size_t(index) < all.size() ? all[size_t(index)] : core::null_entity;
}

// ---- edits ----

template <typename Change>
core::Status Document::edit(const std::string& label, const std::string& merge_key,
                            Change change) {
  const std::string before = text();
  auto status = change();
  ++revision_;
  if (!status) {
    (void)load_text(before);  // a half-made change is not kept
    return status;
  }
  const std::string after = text();
  if (after == before) return core::ok_status();
  const bool merge = !merge_key.empty() && !undo_.empty() && undo_.back().merge_key == merge_key &&
                     redo_.empty();
  if (merge) undo_.back().after = after;
  else undo_.push_back({label, before, after, merge_key});
  redo_.clear();
  return core::ok_status();
}

core::Result<Entity> Document::add_entity(const std::string& name, EntityTemplate t) {
  if (name.empty()) return make_error("an entity needs a name");
  Entity made;
  auto s = edit("add " + name, "", [&]() -> core::Status {
    auto& r = scene_.registry;
    auto named = [&](const std::string& n) {
      const Entity e = r.create();
      r.emplace<scene::Name>(e).value = n;
      r.emplace<scene::Transform>(e);
      return e;
    };
    made = named(name);
    switch (t) {
      case EntityTemplate::empty:
        break;
      case EntityTemplate::mesh:
        r.emplace<scene::Mesh>(made).asset = "builtin:box";
        r.emplace<scene::VirtualContent>(made);
        break;
      case EntityTemplate::phantom_box:
      case EntityTemplate::phantom_plane:
        r.emplace<scene::Mesh>(made).asset =
            t == EntityTemplate::phantom_box ? "builtin:box" : "builtin:plane";
        r.emplace<scene::PhantomOccluder>(made);
        break;
      case EntityTemplate::rig_cameras:
        for (scene::Eye eye : {scene::Eye::left, scene::Eye::right}) {
          const Entity cam = named(name + " " + scene::eye_name(eye));
          auto& tr = r.get<scene::Transform>(cam);
          tr.parent = made;
          tr.translation.x = eye == scene::Eye::left ? -0.032f : 0.032f;  // 64 mm apart
          r.emplace<scene::RigCamera>(cam).eye = eye;
        }
        break;
      case EntityTemplate::display:
        r.emplace<scene::DisplayLayout>(made);
        break;
      case EntityTemplate::capture_background:
        r.emplace<scene::CaptureBackground>(made);
        break;
    }
    return core::ok_status();
  });
  if (!s) return s.error();
  selected_ = made;
  return made;
}

core::Status Document::delete_selected() {
  if (auto s = check_alive(selected_); !s) return make_error("delete: nothing is selected");
  const std::string name = name_of(selected_);
  auto s = edit("delete " + name, "", [&] {
    for (Entity e : subtree(scene_.registry, selected_)) scene_.registry.destroy(e);
    return core::ok_status();
  });
  if (s) selected_ = core::null_entity;
  return s;
}

core::Result<Entity> Document::duplicate_selected() {
  if (!check_alive(selected_)) return make_error("duplicate: nothing is selected");
  Entity copy;
  auto s = edit("duplicate " + name_of(selected_), "", [&] {
    auto& r = scene_.registry;
    std::unordered_map<Entity, Entity> copies;
    for (Entity e : subtree(r, selected_)) {  // parents first, so their copies exist
      const Entity c = r.create();
      copy_components(r, e, c);
      if (auto* t = r.try_get<scene::Transform>(c); t && copies.count(t->parent))
        t->parent = copies[t->parent];
      copies[e] = c;
    }
    copy = copies[selected_];
    if (auto* n = r.try_get<scene::Name>(copy)) n->value += " copy";
    return core::ok_status();
  });
  if (!s) return s.error();
  selected_ = copy;
  return copy;
}

core::Status Document::rename(Entity e, const std::string& name) {
  if (auto s = check_alive(e); !s) return s;
  if (name.empty()) return make_error("an entity needs a name");
  return edit("rename " + name_of(e) + " to " + name, "", [&] {
    auto* n = scene_.registry.try_get<scene::Name>(e);
    (n ? *n : scene_.registry.emplace<scene::Name>(e)).value = name;
    return core::ok_status();
  });
}

core::Status Document::reparent(Entity child, Entity parent) {
  if (auto s = check_alive(child); !s) return s;
  if (!parent.is_null()) {
    if (auto s = check_alive(parent); !s) return s;
    for (Entity p = parent; !p.is_null(); p = parent_of(scene_.registry, p))
      if (p == child)
        return make_error("reparent: " + name_of(parent) + " is " + name_of(child) +
                          " or below it");
  }
  return edit("move " + name_of(child) + " under " + (parent.is_null() ? "the root" : name_of(parent)),
              "", [&] {
                auto* t = scene_.registry.try_get<scene::Transform>(child);
                (t ? *t : scene_.registry.emplace<scene::Transform>(child)).parent = parent;
                return core::ok_status();
              });
}

core::Status Document::add_component(Entity e, const std::string& component) {
  if (auto s = check_alive(e); !s) return s;
  auto known = component_info(component);
  if (!known) return known.error();
  const core::ComponentInfo* info = known.value();
  if (info->try_get(scene_.registry, e))
    return make_error(name_of(e) + " already has a " + component);
  return edit("add " + component + " to " + name_of(e), "", [&] {
    info->emplace_default(scene_.registry, e);
    return core::ok_status();
  });
}

core::Status Document::remove_component(Entity e, const std::string& component) {
  if (auto s = check_alive(e); !s) return s;
  auto known = component_info(component);
  if (!known) return known.error();
  const core::ComponentInfo* info = known.value();
  if (!info->try_get(scene_.registry, e)) return make_error(name_of(e) + " has no " + component);
  return edit("remove " + component + " from " + name_of(e), "", [&] {
    info->remove(scene_.registry, e);
    return core::ok_status();
  });
}

core::Status Document::set_field(Entity e, const std::string& component, const std::string& field,
                                 const core::FieldValue& value, const std::string& merge_key) {
  if (auto s = check_alive(e); !s) return s;
  auto known = component_info(component);
  if (!known) return known.error();
  const core::ComponentInfo* info = known.value();
  const core::FieldInfo* f = info->field(field);
  if (!f) return make_error(component + " has no field '" + field + "'");
  void* c = info->try_get(scene_.registry, e);
  if (!c) return make_error(name_of(e) + " has no " + component);
  if (auto why = f->check(value); !why.empty())
    return make_error(component + "." + field + ": " + why);
  if (f->kind == core::FieldKind::entity) {
    const Entity target = std::get<Entity>(value);
    if (!target.is_null() && !scene_.registry.alive(target))
      return make_error(component + "." + field + ": no such entity");
    if (component == "Transform" && field == "parent") return reparent(e, target);
  }
  return edit("set " + component + "." + field + " of " + name_of(e), merge_key, [&] {
    f->set(info->try_get(scene_.registry, e), value);
    return core::ok_status();
  });
}

core::Status Document::set_field_json(Entity e, const std::string& component_dot_field,
                                      const std::string& json_value) {
  const size_t dot = component_dot_field.find('.');
  if (dot == std::string::npos)
    return make_error("'" + component_dot_field + "' is not Component.field");
  const std::string component = component_dot_field.substr(0, dot),
                    field = component_dot_field.substr(dot + 1);
  auto known = component_info(component);
  if (!known) return known.error();
  const core::ComponentInfo* info = known.value();
  const core::FieldInfo* f = info->field(field);
  if (!f) return make_error(component + " has no field '" + field + "'");
  if (f->kind == core::FieldKind::entity) {  // by name, or null
    const auto j = nlohmann::json::parse(json_value, nullptr, false);
    if (j.is_null()) return set_field(e, component, field, core::null_entity);
    if (!j.is_string()) return make_error(component_dot_field + ": expected an entity's name or null");
    const Entity target = find(j.get<std::string>());
    if (target.is_null()) return make_error(component_dot_field + ": no entity named " + json_value);
    return set_field(e, component, field, target);
  }
  auto value = scene::parse_field_value(*f, json_value);
  if (!value) return make_error(component + "." + value.error().message);
  return set_field(e, component, field, value.value());
}

core::Status Document::reset_component(Entity e, const std::string& component) {
  if (auto s = check_alive(e); !s) return s;
  auto known = component_info(component);
  if (!known) return known.error();
  const core::ComponentInfo* info = known.value();
  if (!info->try_get(scene_.registry, e)) return make_error(name_of(e) + " has no " + component);
  return edit("reset " + component + " of " + name_of(e), "", [&] {
    void* c = info->try_get(scene_.registry, e);
    for (const core::FieldInfo& f : info->fields) f.set(c, f.default_value);
    return core::ok_status();
  });
}

std::string Document::scene_relative(const fs::path& file) const {
  return fs::absolute(file).lexically_normal().lexically_relative(fs::absolute(scene_.folder).lexically_normal())
      .generic_string();
}

core::Status Document::set_path_field(Entity e, const std::string& component,
                                      const std::string& field, const fs::path& file) {
  return set_field(e, component, field, scene_relative(file));
}

core::Result<Entity> Document::import_model(const fs::path& model) {
  auto loaded = scene::load_gltf(model);
  if (!loaded) return loaded.error();
  const std::string asset = scene_relative(model);
  Entity root;
  auto s = edit("import " + model.filename().string(), "", [&]() -> core::Status {
    auto r = scene::import_gltf(scene_, loaded.value(), asset, model.stem().string());
    if (!r) return r.error();
    root = r.value();
    return core::ok_status();
  });
  if (!s) return s.error();
  selected_ = root;
  return root;
}

// ---- history ----

core::Status Document::undo() {
  if (undo_.empty()) return make_error("nothing to undo");
  Step step = undo_.back();
  if (auto s = load_text(step.before); !s) return s;
  undo_.pop_back();
  redo_.push_back(std::move(step));
  return core::ok_status();
}

core::Status Document::redo() {
  if (redo_.empty()) return make_error("nothing to redo");
  Step step = redo_.back();
  if (auto s = load_text(step.after); !s) return s;
  redo_.pop_back();
  undo_.push_back(std::move(step));
  return core::ok_status();
}

std::vector<std::string> Document::history() const {
  std::vector<std::string> out;
  for (const Step& s : undo_) out.push_back(s.label);
  return out;
}

}  // namespace mrfs::editor
