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

// One field's value from JSON written as a .mrscene file writes it ("[0, 1, 0]", "\"left\"",
// "0.5"), checked against the field's kind and range. Entity fields are refused: in a file
// they are ids, which only mean something within it.
core::Result<core::FieldValue> parse_field_value(const core::FieldInfo& field,
                                                 const std::string& json_text);

core::Status save_scene(const std::filesystem::path& path, Scene& scene);
core::Result<Scene> load_scene(const std::filesystem::path& path);

}  // namespace mrfs::scene
