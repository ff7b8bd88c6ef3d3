// A scene: the entity registry plus the folder its relative asset paths are resolved against.
#pragma once

#include <filesystem>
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

}  // namespace mrfs::scene
