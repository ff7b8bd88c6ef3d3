// Loaded assets, shared by every entity that refers to them: glTF models by resolved path and
// the built-in shapes. A failed load is remembered too, so it is reported once per path.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "engine/core/result.h"
#include "engine/scene/mesh_data.h"
#include "engine/scene/scene.h"

namespace mrfs::scene {

// The geometry of one Mesh component plus the textures its materials index.
struct ResolvedMesh {
  const MeshData* mesh;
  const std::vector<Texture>* textures;
};

class AssetCache {
 public:
  AssetCache();
  // Renderers keep GPU copies keyed by the addresses of this cache's data; a copy would alias
  // them, so the cache is neither copied nor moved.
  AssetCache(const AssetCache&) = delete;
  AssetCache& operator=(const AssetCache&) = delete;

  // Unique per cache for the life of the process: a renderer that sees a new id drops the GPU
  // copies it made of another cache's data, whose addresses a new cache may reuse.
  uint64_t id() const { return id_; }

  core::Result<const Model*> model(const std::filesystem::path& path);
  core::Result<ResolvedMesh> resolve(const Scene& scene, const Mesh& mesh);
  // An image file (PNG, JPEG) as an 8-bit RGBA texture.
  core::Result<const Texture*> texture(const std::filesystem::path& path);

 private:
  std::map<std::string, core::Result<Model>> models_;
  std::map<std::string, MeshData> builtins_;
  std::map<std::string, core::Result<Texture>> textures_;
  std::vector<Texture> no_textures_;
  uint64_t id_;
};

}  // namespace mrfs::scene
