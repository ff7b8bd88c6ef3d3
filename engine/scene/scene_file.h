// .mrscene files: versioned JSON written and read through component reflection.
//
//   {"format": "mrscene", "version": 1,
//    "entities": [{"id": 0, "components": {"Name": {"value": "box"}, "Transform": {...}}}]}
//
// Entity references are file ids (null for none). Fields left out take their defaults, so
// scenes can be written by hand; unknown components or fields, wrong types, values out of
// range, dangling references and parent cycles are refused with the file, entity and field.
#pragma once

#include <filesystem>
#include <string>

#include "engine/core/result.h"
#include "engine/scene/scene.h"

namespace mrfs::scene {

inline constexpr int scene_file_version = 1;

std::string scene_to_json(Scene& scene);
core::Result<Scene> scene_from_json(const std::string& text, const std::string& source_name,
                                    const std::filesystem::path& folder);

core::Status save_scene(const std::filesystem::path& path, Scene& scene);
core::Result<Scene> load_scene(const std::filesystem::path& path);

}  // namespace mrfs::scene
