// A scene: the entity registry plus the folder its relative asset paths are resolved against.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include <glm/mat4x4.hpp>

#include "engine/core/registry.h"
#include "engine/scene/components.h"

namespace mrfs::scene {

struct Scene {
  core::Registry registry;
  std::filesystem::path folder;  // where relative paths in components point from

  std::filesystem::path resolve(const std::string& relative) const { return folder / relative; }
};

// Local matrix of a transform: T * R * S.
glm::mat4 local_matrix(const Transform& t);

// World matrix of an entity, following Transform parents (an entity without Transform is at
// the origin). Parent chains are validated acyclic when a scene is loaded.
glm::mat4 world_matrix(core::Registry& registry, core::Entity entity);

// Calls visit(path) for every field that holds a file path relative to the scene folder
// (Mesh.asset unless builtin:, a non-empty Material.base_color_texture, CaptureBackground.capture):
// what must be rewritten when a scene file moves to another folder.
void for_each_relative_path(Scene& scene, const std::function<void(std::string&)>& visit);

// Rewrites those paths so that they point at the same files from `to` as they did from the
// scene's folder, and makes `to` the scene's folder.
void move_scene_folder(Scene& scene, const std::filesystem::path& to);

}  // namespace mrfs::scene
