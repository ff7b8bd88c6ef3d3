// File helpers shared by every module that writes user data: writes go to a temporary file
// in the same folder and are renamed over the target, so a crash never leaves half a file.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "engine/core/result.h"

namespace mrfs::core {

Result<std::string> read_text_file(const std::filesystem::path& path);

// Calls write(temp_path); on success renames temp_path to path, otherwise removes it.
Status write_atomically(const std::filesystem::path& path,
                        const std::function<Status(const std::filesystem::path&)>& write);

Status write_text_file_atomically(const std::filesystem::path& path, const std::string& text);

// Whether a path names a regular file / a folder / anything. Never throws: names read from
// files can be anything (longer than the file system allows, say), and are simply not there.
bool is_file(const std::filesystem::path& path);
bool is_folder(const std::filesystem::path& path);
bool path_exists(const std::filesystem::path& path);

}  // namespace mrfs::core
