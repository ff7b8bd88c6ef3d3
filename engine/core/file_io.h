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

}  // namespace mrfs::core
