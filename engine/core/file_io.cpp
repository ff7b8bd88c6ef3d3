#include "engine/core/file_io.h"

#include <unistd.h>

#include <cerrno>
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

namespace {
// Says so when a failed write ran out of space: the cause a user can act on, which the
// libraries' own messages ("write failed", "Error writing") hide.
std::string disk_full_note(const fs::path& path, int error_number) {
  std::error_code ec;
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const fs::space_info space = fs::space(folder, ec);
  if (error_number != ENOSPC && error_number != EDQUOT && (ec || space.available >= (64u << 10)))
    return "";
  return " (disk full: " + (ec ? std::string("no") : std::to_string(space.available)) +
         " bytes free in " + folder.string() + ")";
}
}  // namespace

Status write_atomically(const fs::path& path, const std::function<Status(const fs::path&)>& write) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  if (ec)
    return make_error(path.parent_path().string() + ": cannot create folder: " + ec.message());
  fs::path temp = path;
  temp += ".tmp-" + std::to_string(::getpid());
  errno = 0;
  Status written = write(temp);
  if (!written) {
    const int error_number = errno;
    fs::remove(temp, ec);
    return make_error(written.error().message + disk_full_note(path, error_number));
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
