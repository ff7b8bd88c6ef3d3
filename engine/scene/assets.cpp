#include "engine/scene/assets.h"

#include <atomic>

#include <stb_image.h>

#include "engine/scene/gltf_loader.h"

namespace mrfs::scene {

AssetCache::AssetCache() {
  static std::atomic<uint64_t> next_id{1};
  id_ = next_id++;
}


core::Result<const Model*> AssetCache::model(const std::filesystem::path& path) {
  const std::string key = path.lexically_normal().string();
  auto it = models_.find(key);
  if (it == models_.end()) it = models_.emplace(key, load_gltf(path)).first;
  if (!it->second) return it->second.error();
  return &it->second.value();
}

namespace {
core::Result<Texture> load_texture_file(const std::filesystem::path& path) {
  int w = 0, h = 0, channels = 0;
  stbi_uc* data = stbi_load(path.c_str(), &w, &h, &channels, 4);  // expanded to RGBA
  if (!data)
    return core::make_error(path.string() + ": cannot read image: " + stbi_failure_reason());
  Texture t{w, h, std::vector<uint8_t>(data, data + size_t(w) * size_t(h) * 4)};
  stbi_image_free(data);
  return t;
}
}  // namespace

core::Result<const Texture*> AssetCache::texture(const std::filesystem::path& path) {
  const std::string key = path.lexically_normal().string();
  auto it = textures_.find(key);
  if (it == textures_.end()) it = textures_.emplace(key, load_texture_file(path)).first;
  if (!it->second) return it->second.error();
  return &it->second.value();
}

core::Result<ResolvedMesh> AssetCache::resolve(const Scene& scene, const Mesh& mesh) {
  constexpr std::string_view builtin = "builtin:";
  if (mesh.asset.rfind(builtin, 0) == 0) {
    const std::string shape = mesh.asset.substr(builtin.size());
    auto it = builtins_.find(shape);
    if (it == builtins_.end()) {
      auto made = builtin_mesh(shape);
      if (!made) return made.error();
      it = builtins_.emplace(shape, std::move(made.value())).first;
    }
    return ResolvedMesh{&it->second, &no_textures_};
  }
  auto m = model(scene.resolve(mesh.asset));
  if (!m) return m.error();
  const Model& model = *m.value();
  if (mesh.node < 0 || size_t(mesh.node) >= model.nodes.size())
    return core::make_error(mesh.asset + ": Mesh.node " + std::to_string(mesh.node) +
                            " is not a node of the model");
  const int index = model.nodes[size_t(mesh.node)].mesh;
  if (index < 0)
    return core::make_error(mesh.asset + ": node " + std::to_string(mesh.node) + " has no mesh");
  return ResolvedMesh{&model.meshes[size_t(index)], &model.textures};
}

}  // namespace mrfs::scene
