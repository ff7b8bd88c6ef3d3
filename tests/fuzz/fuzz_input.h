// Shared by the fuzz targets: the fuzzer's bytes as text, or as a file for parsers that read
// files (written to a per-process path in /dev/shm, fast and never left on disk).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace mrfs::fuzz {

inline std::string as_text(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

inline std::filesystem::path as_file(const uint8_t* data, size_t size, const char* name) {
  const std::filesystem::path dir =
      std::filesystem::path("/dev/shm") / ("mrfs-fuzz-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / name;
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return file;
}

}  // namespace mrfs::fuzz
