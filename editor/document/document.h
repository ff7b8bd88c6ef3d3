// The editor's document: the open scene, its selection and the undo history. Every edit the
// UI or a script makes goes through here, so all of it is testable without a window.
//
// Undo keeps the scene's .mrscene text before and after each step: undoing reloads the text
// before, so ids (the order of entities in the file), children and components come back
// exactly, and a save after an undo is the file from before the edit, byte for byte.
// Consecutive edits with the same merge key (one field dragged with a slider) are one step.
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/reflection.h"
#include "engine/core/result.h"
#include "engine/scene/scene.h"

namespace mrfs::editor {

// What add_entity makes (the hierarchy pane's "create" menu).
enum class EntityTemplate {
  empty,               // Name + Transform
  mesh,                // + Mesh (builtin:box until an asset is chosen) + VirtualContent
  phantom_box,         // + Mesh builtin:box + PhantomOccluder
  phantom_plane,       // + Mesh builtin:plane + PhantomOccluder
  rig_cameras,         // a rig with a left and a right RigCamera 64 mm apart
  display,             // + DisplayLayout
  capture_background,  // + CaptureBackground
};
core::Result<EntityTemplate> parse_entity_template(const std::string& name);
const char* entity_template_name(EntityTemplate t);

class Document {
 public:
  // An empty, untitled scene whose relative paths resolve against `folder`.
  explicit Document(std::filesystem::path folder = std::filesystem::current_path());

  // ---- files ----
  // Replaces the document with the scene at path; on any error the document is untouched.
  core::Status open(const std::filesystem::path& path);
  // Starts a new, untitled scene (the history is cleared).
  void new_scene(std::filesystem::path folder);
  // Writes atomically (a failed save keeps the old file). Without a path, to the document's own
  // file; an untitled document needs one. Saving elsewhere makes that the document's file.
  core::Status save(std::optional<std::filesystem::path> path = std::nullopt);
  const std::filesystem::path& path() const { return path_; }  // empty: untitled
  bool dirty() { return text() != saved_text_; }
  // The scene as .mrscene text, now (written again only after a change).
  const std::string& text();
  // For reading: every change goes through the functions below, which count revisions.
  scene::Scene& scene() { return scene_; }
  // Changes whenever the scene may have changed (an edit, undo, redo, open, new, save), so a
  // view of it knows when to look again without comparing the scene.
  uint64_t revision() const { return revision_; }

  // ---- autosave ----
  // Beside the scene: <file>.autosave; untitled documents use <folder>/untitled.mrscene.autosave.
  std::filesystem::path autosave_path() const;
  // Writes the autosave file when the document is dirty and `interval` has passed since the
  // last one; removes it when the document is clean. Returns whether it wrote.
  core::Result<bool> autosave_if_due(std::chrono::steady_clock::time_point now,
                                     std::chrono::seconds interval = std::chrono::seconds(30));
  // An autosave newer than the scene file it belongs to (left by a crash), if there is one.
  static std::optional<std::filesystem::path> recoverable_autosave(
      const std::filesystem::path& scene_file);
  // Opens the scene file, then applies its autosave as an undoable step (dirty until saved).
  core::Status recover(const std::filesystem::path& scene_file);

  // ---- selection ----
  core::Entity selected() const { return selected_; }
  core::Status select(core::Entity e);
  core::Status select_by_name(const std::string& name);
  void clear_selection() { selected_ = core::null_entity; }
  // The first entity with that Name, or null.
  core::Entity find(const std::string& name);
  std::string name_of(core::Entity e);

  // ---- edits (each one undo step; the new entity is selected where one is made) ----
  core::Result<core::Entity> add_entity(const std::string& name, EntityTemplate t);
  core::Status delete_selected();  // with its children
  core::Result<core::Entity> duplicate_selected();  // with its children, named "<name> copy"
  core::Status rename(core::Entity e, const std::string& name);
  // Moves an entity under another (null: the root). Its local Transform stays, so it now
  // moves with the new parent.
  core::Status reparent(core::Entity child, core::Entity parent);
  core::Status add_component(core::Entity e, const std::string& component);
  core::Status remove_component(core::Entity e, const std::string& component);
  // Sets one field; edits with the same non-empty merge_key in a row merge into one step.
  core::Status set_field(core::Entity e, const std::string& component, const std::string& field,
                         const core::FieldValue& value, const std::string& merge_key = "");
  // "Component.field" and a JSON value as the .mrscene file writes it; entity fields take the
  // entity's name (or null).
  core::Status set_field_json(core::Entity e, const std::string& component_dot_field,
                              const std::string& json_value);
  core::Status reset_component(core::Entity e, const std::string& component);  // to defaults
  // Sets a path field to a file or folder, written relative to the scene's folder as the
  // scene file stores it.
  core::Status set_path_field(core::Entity e, const std::string& component, const std::string& field,
                              const std::filesystem::path& file);
  // A file's path as the scene stores it: relative to the scene's folder, '/' separated.
  std::string scene_relative(const std::filesystem::path& file) const;
  // A glTF/GLB file's node hierarchy under a new root (stored relative to the scene folder).
  core::Result<core::Entity> import_model(const std::filesystem::path& model);

  // ---- history ----
  bool can_undo() const { return undo_.size() > 0; }
  bool can_redo() const { return redo_.size() > 0; }
  core::Status undo();
  core::Status redo();
  // The label of each undoable step, oldest first.
  std::vector<std::string> history() const;

 private:
  struct Step {
    std::string label, before, after, merge_key;
  };
  // Runs an edit: the text before, the change, the text after; nothing is recorded when the
  // change fails (the scene is restored) or changes nothing.
  template <typename Change>
  core::Status edit(const std::string& label, const std::string& merge_key, Change change);
  core::Status load_text(const std::string& text);
  // Entities are remembered across reloads by their place in the file.
  int file_index(core::Entity e);
  core::Entity entity_at(int index);
  core::Status check_alive(core::Entity e) const;

  scene::Scene scene_;
  std::filesystem::path path_;
  std::string saved_text_;
  uint64_t revision_ = 0;
  std::string text_;  // text() of text_revision_
  uint64_t text_revision_ = UINT64_MAX;
  core::Entity selected_ = core::null_entity;
  std::vector<Step> undo_, redo_;
  std::chrono::steady_clock::time_point last_autosave_{};
};

}  // namespace mrfs::editor
