#include "engine/scene/assets.h"

#include "engine/scene/gltf_loader.h"

namespace mrfs::scene {

core::Result<const Model*> AssetCache::model(const std::filesystem::path& path) {
  const std::string key = path.lexically_normal().string();
  auto it = models_.find(key);
  if (it == models_.end()) it = models_.emplace(key, load_gltf(path)).first;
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
