// glTF 2.0 / GLB loading with tinygltf, validated before anything is used: accessor and
// buffer-view bounds, index ranges, node references. Files are read only from inside the
// model's folder (tinygltf's filesystem callbacks refuse any other path).
#pragma once

#include <filesystem>

#include "engine/core/result.h"
#include "engine/scene/mesh_data.h"
#include "engine/scene/scene.h"

namespace mrfs::scene {

core::Result<Model> load_gltf(const std::filesystem::path& path);

// Adds the model's node hierarchy to the scene under one new root entity named after the
// file: one entity per node (Name, Transform, and Mesh + VirtualContent where the node has a
// mesh). `asset` is the path the Mesh components store (relative to the scene folder).
core::Result<core::Entity> import_gltf(Scene& scene, const Model& model, const std::string& asset,
                                       const std::string& root_name);

}  // namespace mrfs::scene
