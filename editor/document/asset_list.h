// What the editor's asset browser and path pickers offer: the models, images, captures and
// scenes under the project's assets/ and content/ folders.
#pragma once

#include <filesystem>
#include <vector>

#include "engine/core/reflection.h"

namespace mrfs::editor {

enum class AssetFile { model, image, capture, scene };

struct AssetEntry {
  AssetFile kind;
  std::filesystem::path path;  // as found under its root (root/...)
};

// Models (.gltf, .glb), images (.png, .jpg, .jpeg), captures (folders holding capture.json;
// their frames are not listed) and scenes (.mrscene) under each root, sorted by path within
// each kind. Roots that do not exist are skipped; unreadable folders end their walk there.
std::vector<AssetEntry> list_assets(const std::vector<std::filesystem::path>& roots);

// The asset file kind a reflected path field takes, if it names one.
std::optional<AssetFile> asset_file_of(core::AssetKind kind);

}  // namespace mrfs::editor
