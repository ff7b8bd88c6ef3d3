#include "editor/document/asset_list.h"

#include <algorithm>

namespace mrfs::editor {
namespace fs = std::filesystem;

namespace {
std::optional<AssetFile> kind_of_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".gltf" || ext == ".glb") return AssetFile::model;
  if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") return AssetFile::image;
  if (ext == ".mrscene") return AssetFile::scene;
  return std::nullopt;
}
}  // namespace

std::vector<AssetEntry> list_assets(const std::vector<fs::path>& roots) {
  std::vector<AssetEntry> out;
  for (const fs::path& root : roots) {
    std::error_code ec;
    if (!fs::is_directory(root, ec)) continue;
    for (auto it = fs::recursive_directory_iterator(root, fs::directory_options::skip_permission_denied, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      std::error_code e2;
      if (it->is_directory(e2)) {
        if (fs::is_regular_file(it->path() / "capture.json", e2)) {
          out.push_back({AssetFile::capture, it->path()});
          it.disable_recursion_pending();  // its frames are the capture's, not assets
        }
        continue;
      }
      if (auto kind = kind_of_file(it->path()); kind && it->is_regular_file(e2))
        out.push_back({*kind, it->path()});
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const AssetEntry& a, const AssetEntry& b) {
    return a.kind != b.kind ? int(a.kind) < int(b.kind) : a.path < b.path;
  });
  return out;
}

std::optional<AssetFile> asset_file_of(core::AssetKind kind) {
  switch (kind) {
    case core::AssetKind::model:
      return AssetFile::model;
    case core::AssetKind::image:
      return AssetFile::image;
    case core::AssetKind::capture:
      return AssetFile::capture;
    case core::AssetKind::none:
      break;
  }
  return std::nullopt;
}

}  // namespace mrfs::editor
