// glTF 2.0 / GLB loading with tinygltf, validated before anything is used: accessor and
// buffer-view bounds, index ranges, node references. Files are read only from inside the
// model's folder (tinygltf's filesystem callbacks refuse any other path).
#pragma once

#include <filesystem>

#include "engine/core/result.h"
#include "engine/scene/mesh_data.h"
#include "engine/scene/scene.h"

namespace mrfs::scene {

// What a model may make the loader allocate, checked before it is: a 100-byte JPEG header can
// claim 65535x65535 pixels (16 GiB decoded), a buffer can name a file of any size.
struct GltfLimits {
  uintmax_t max_file_bytes = uintmax_t(1) << 30;  // the .gltf/.glb and each file it names
  long max_image_pixels = 64l << 20;                 // per texture (8192x8192)
};

core::Result<Model> load_gltf(const std::filesystem::path& path, const GltfLimits& limits = {});

// Adds the model's node hierarchy to the scene under one new root entity named after the
// file: one entity per node (Name, Transform, and Mesh + VirtualContent where the node has a
// mesh). `asset` is the path the Mesh components store (relative to the scene folder).
core::Result<core::Entity> import_gltf(Scene& scene, const Model& model, const std::string& asset,
                                       const std::string& root_name);

}  // namespace mrfs::scene
