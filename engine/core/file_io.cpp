#include "engine/core/file_io.h"

#include <unistd.h>
#include <fstream>
#include <sstream>

namespace mrfs::core {
namespace fs = std::filesystem;

Result<std::string> read_text_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(path.string() + ": cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return make_error(path.string() + ": read failed");
  return text.str();
}

Status write_atomically(const fs::path& path, const std::function<Status(const fs::path&)>& write) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  if (ec)
    return make_error(path.parent_path().string() + ": cannot create folder: " + ec.message());
  fs::path temp = path;
  temp += ".tmp-" + std::to_string(::getpid());
  Status written = write(temp);
  if (!written) {
    fs::remove(temp, ec);
    return written;
  }
  fs::rename(temp, path, ec);
  if (ec) {
    fs::remove(temp, ec);
    return make_error(path.string() + ": cannot replace: " + ec.message());
  }
  return ok_status();
}

Status write_text_file_atomically(const fs::path& path, const std::string& text) {
  return write_atomically(path, [&](const fs::path& temp) -> Status {
    std::ofstream out(temp, std::ios::binary);
    out << text;
    out.close();
    if (!out) return make_error(temp.string() + ": write failed");
    return ok_status();
  });
}

bool is_file(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

bool is_folder(const fs::path& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

bool path_exists(const fs::path& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

}  // namespace mrfs::core
