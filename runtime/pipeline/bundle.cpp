#include "runtime/pipeline/bundle.h"

#include <sys/stat.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>
#include <openssl/evp.h>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/scene/components.h"
#include "engine/scene/scene_file.h"
#include "runtime/rig/capture_folder.h"

#ifndef MRFS_VERSION
#define MRFS_VERSION "unknown"
#endif

namespace mrfs::pipeline {
namespace fs = std::filesystem;
using core::make_error;
using json = nlohmann::ordered_json;

core::Result<std::string> sha256_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(path.string() + ": cannot be read");
  EVP_MD_CTX* md = EVP_MD_CTX_new();
  EVP_DigestInit_ex(md, EVP_sha256(), nullptr);
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    EVP_DigestUpdate(md, buffer.data(), size_t(in.gcount()));
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestFinal_ex(md, digest, &length);
  EVP_MD_CTX_free(md);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < length; ++i) {
    out += hex[digest[i] >> 4];
    out += hex[digest[i] & 15];
  }
  return out;
}

core::Status check_bundle_path(const std::string& path) {
  if (path.empty()) return make_error("an empty path");
  if (path.front() == '/' || path.find('\\') != std::string::npos || path.find(':') != std::string::npos)
    return make_error("'" + path + "' is not a relative path inside the bundle");
  size_t start = 0;
  while (start <= path.size()) {
    const size_t slash = path.find('/', start);
    const std::string part = path.substr(start, slash - start);
    if (part.empty() || part == "." || part == "..")
      return make_error("'" + path + "' leaves the bundle or has an empty part");
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return core::ok_status();
}

namespace {
// ---- making a bundle ----

// glTF URIs are percent-encoded (RFC 3986).
std::string percent_decoded(const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size()) {
      out += char(std::strtol(uri.substr(i + 1, 2).c_str(), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

// The files a .gltf model references (buffers and images, not data: URIs), relative to it.
core::Result<std::vector<std::string>> gltf_dependencies(const fs::path& model) {
  if (model.extension() != ".gltf") return std::vector<std::string>{};  // .glb: self-contained
  auto text = core::read_text_file(model);
  if (!text) return text.error();
  const json doc = json::parse(text.value(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return make_error(model.string() + ": not JSON");
  std::vector<std::string> out;
  for (const char* list : {"buffers", "images"}) {
    if (!doc.contains(list) || !doc[list].is_array()) continue;
    for (const auto& item : doc[list]) {
      if (!item.is_object() || !item.contains("uri") || !item["uri"].is_string()) continue;
      const std::string uri = item["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) continue;
      const std::string path = percent_decoded(uri);
      if (auto s = check_bundle_path(path); !s)
        return make_error(model.string() + ": " + list + " uri " + s.error().message +
                          " (a bundled model keeps its files beside it)");
      out.push_back(path);
    }
  }
  return out;
}

core::Status copy_file_into(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::create_directories(to.parent_path(), ec);
  if (ec) return make_error(to.parent_path().string() + ": " + ec.message());
  if (!core::is_file(from)) return make_error(from.string() + ": no such file");
  fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec);
  if (ec) return make_error("copying " + from.string() + ": " + ec.message());
  return core::ok_status();
}

// Copies the scene's referenced files into `staging` and points the scene at them.
class BundleWriter {
 public:
  BundleWriter(scene::Scene& sc, fs::path staging) : sc_(sc), staging_(std::move(staging)) {}

  // A model or texture: its own folder assets/<k>-<name>/, with a model's dependencies.
  core::Result<std::string> asset(const std::string& reference) {
    if (auto it = copied_.find(reference); it != copied_.end()) return it->second;
    const fs::path from = sc_.resolve(reference);
    const std::string folder = "assets/" + std::to_string(copied_.size()) + "-" +
                               from.stem().string();
    const std::string to = folder + "/" + from.filename().string();
    if (auto s = copy_file_into(from, staging_ / to); !s) return s.error();
    auto deps = gltf_dependencies(from);
    if (!deps) return deps.error();
    for (const std::string& d : deps.value())
      if (auto s = copy_file_into(from.parent_path() / d, staging_ / folder / d); !s)
        return s.error();
    copied_[reference] = to;
    return to;
  }

  // The recording, as capture.json lists it.
  core::Result<std::string> capture(const std::string& reference) {
    if (!capture_.empty()) {
      if (reference != capture_reference_)
        return make_error("the scene names two captures; a bundle holds one");
      return capture_;
    }
    auto c = rig::load_capture(sc_.resolve(reference));
    if (!c) return c.error();
    std::vector<std::string> files = {"capture.json"};
    for (const auto& f : c.value().frames) files.push_back(f.file);
    for (const auto& g : c.value().ground_truth) files.push_back(g.file);
    for (const std::string& f : files) {
      if (auto s = check_bundle_path(f); !s) return make_error(reference + ": " + s.error().message);
      if (auto s = copy_file_into(c.value().folder / f, staging_ / "capture" / f); !s)
        return s.error();
    }
    capture_reference_ = reference;
    capture_ = "capture";
    return capture_;
  }

 private:
  scene::Scene& sc_;
  fs::path staging_;
  std::map<std::string, std::string> copied_;
  std::string capture_, capture_reference_;
};

core::Status rewrite_references(scene::Scene& sc, BundleWriter& writer) {
  core::Status status = core::ok_status();
  auto keep = [&](core::Result<std::string> r, std::string& field) {
    if (!status) return;
    if (!r) status = r.error();
    else field = r.value();
  };
  sc.registry.view<scene::Mesh>().each([&](core::Entity, scene::Mesh& m) {
    if (m.asset.rfind("builtin:", 0) != 0) keep(writer.asset(m.asset), m.asset);
  });
  sc.registry.view<scene::Material>().each([&](core::Entity, scene::Material& m) {
    if (!m.base_color_texture.empty()) keep(writer.asset(m.base_color_texture), m.base_color_texture);
  });
  sc.registry.view<scene::CaptureBackground>().each([&](core::Entity, scene::CaptureBackground& c) {
    keep(writer.capture(c.capture), c.capture);
  });
  return status;
}

// Every regular file under dir (relative, sorted); links and other kinds are errors.
core::Result<std::vector<std::string>> list_files(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    const fs::path rel = fs::relative(it->path(), dir);
    if (it->is_symlink()) return make_error(rel.generic_string() + " is a link");
    if (it->is_directory()) continue;
    if (!it->is_regular_file()) return make_error(rel.generic_string() + " is not a plain file");
    out.push_back(rel.generic_string());
  }
  if (ec) return make_error(dir.string() + ": " + ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

core::Result<Manifest> write_manifest(const fs::path& dir, const std::string& scene_path) {
  auto files = list_files(dir);
  if (!files) return files.error();
  Manifest m;
  m.mrfs_version = MRFS_VERSION;
  m.scene = scene_path;
  json list = json::array();
  for (const std::string& f : files.value()) {
    if (f == "manifest.json") continue;
    auto hash = sha256_file(dir / f);
    if (!hash) return hash.error();
    const uint64_t size = fs::file_size(dir / f);
    m.files.push_back({f, size, hash.value()});
    list.push_back({{"path", f}, {"size", size}, {"sha256", hash.value()}});
  }
  json doc = {{"format", "mrfs.bundle"},
              {"version", bundle_format_version},
              {"mrfs_version", m.mrfs_version},
              {"scene", scene_path},
              {"files", list}};
  m.text = doc.dump(2) + "\n";
  if (auto s = core::write_text_file_atomically(dir / "manifest.json", m.text); !s) return s.error();
  return m;
}

// Replaces `to` with `from` (a folder), keeping nothing of the old one.
core::Status move_into_place(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  const fs::path old = to.string() + ".old";
  fs::remove_all(old, ec);
  if (fs::exists(to)) fs::rename(to, old, ec);
  if (ec) return make_error(to.string() + ": " + ec.message());
  fs::rename(from, to, ec);
  if (ec) return make_error(to.string() + ": " + ec.message());
  fs::remove_all(old, ec);
  return core::ok_status();
}

// ---- reading a bundle ----

core::Result<Manifest> parse_manifest(const std::string& text, const std::string& where) {
  const json doc = json::parse(text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return make_error(where + ": not a JSON object");
  auto field = [&](const char* name, json::value_t type) -> core::Status {
    if (!doc.contains(name) || doc[name].type() != type)
      return make_error(where + ": field '" + name + "' is missing or of the wrong type");
    return core::ok_status();
  };
  for (auto [name, type] : {std::pair{"format", json::value_t::string},
                            std::pair{"scene", json::value_t::string},
                            std::pair{"files", json::value_t::array}})
    if (auto s = field(name, type); !s) return s.error();
  if (doc["format"] != "mrfs.bundle") return make_error(where + ": format is not mrfs.bundle");
  if (!doc.contains("version") || !doc["version"].is_number_integer() ||
      doc["version"].get<int>() != bundle_format_version)
    return make_error(where + ": version is not " + std::to_string(bundle_format_version));
  Manifest m;
  m.text = text;
  m.scene = doc["scene"].get<std::string>();
  if (doc.contains("mrfs_version") && doc["mrfs_version"].is_string())
    m.mrfs_version = doc["mrfs_version"].get<std::string>();
  for (size_t i = 0; i < doc["files"].size(); ++i) {
    const json& f = doc["files"][i];
    const std::string at = where + ": files[" + std::to_string(i) + "]";
    if (!f.is_object() || !f.contains("path") || !f["path"].is_string() || !f.contains("size") ||
        !f["size"].is_number_unsigned() || !f.contains("sha256") || !f["sha256"].is_string())
      return make_error(at + ": needs path (string), size (unsigned) and sha256 (string)");
    BundleFile b{f["path"].get<std::string>(), f["size"].get<uint64_t>(),
                 f["sha256"].get<std::string>()};
    if (auto s = check_bundle_path(b.path); !s) return make_error(at + ": " + s.error().message);
    m.files.push_back(std::move(b));
  }
  if (auto s = check_bundle_path(m.scene); !s) return make_error(where + ": scene: " + s.error().message);
  return m;
}
}  // namespace

core::Result<Manifest> make_bundle(const fs::path& scene_file, const fs::path& out) {
  auto loaded = scene::load_scene(scene_file);
  if (!loaded) return loaded.error();
  scene::Scene& sc = loaded.value();
  const fs::path staging = out.string() + ".partial";
  std::error_code ec;
  fs::remove_all(staging, ec);
  fs::create_directories(staging, ec);
  if (ec) return make_error(staging.string() + ": " + ec.message());
  auto fail = [&](const core::Error& e) -> core::Result<Manifest> {
    fs::remove_all(staging, ec);
    return make_error("bundle " + scene_file.string() + ": " + e.message);
  };
  BundleWriter writer(sc, staging);
  if (auto s = rewrite_references(sc, writer); !s) return fail(s.error());
  sc.folder = staging;
  if (auto s = scene::save_scene(staging / "scene.mrscene", sc); !s) return fail(s.error());
  auto manifest = write_manifest(staging, "scene.mrscene");
  if (!manifest) return fail(manifest.error());
  if (auto s = move_into_place(staging, out); !s) return fail(s.error());
  return manifest;
}

core::Result<Manifest> verify_bundle(const fs::path& dir) {
  const std::string where = (dir / "manifest.json").string();
  struct stat st {};
  if (lstat(where.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
    return make_error(where + ": missing, or not a plain file");
  auto text = core::read_text_file(dir / "manifest.json");
  if (!text) return text.error();
  auto manifest = parse_manifest(text.value(), where);
  if (!manifest) return manifest.error();
  const Manifest& m = manifest.value();
  auto present = list_files(dir);  // refuses links anywhere in the bundle
  if (!present) return make_error(dir.string() + ": " + present.error().message);
  std::set<std::string> listed;
  for (const BundleFile& f : m.files) listed.insert(f.path);
  for (const std::string& p : present.value())
    if (p != "manifest.json" && !listed.count(p))
      return make_error(dir.string() + ": " + p + " is not in the manifest");
  if (!listed.count(m.scene)) return make_error(where + ": the scene " + m.scene + " is not listed");
  for (const BundleFile& f : m.files) {
    const fs::path path = dir / f.path;
    std::error_code ec;
    const uint64_t size = fs::file_size(path, ec);
    if (ec) return make_error(dir.string() + ": " + f.path + " is missing");
    if (size != f.size)
      return make_error(dir.string() + ": " + f.path + " is " + std::to_string(size) +
                        " bytes, the manifest says " + std::to_string(f.size));
    auto hash = sha256_file(path);
    if (!hash) return hash.error();
    if (hash.value() != f.sha256)
      return make_error(dir.string() + ": " + f.path + " has SHA-256 " + hash.value() +
                        ", the manifest says " + f.sha256);
  }
  return manifest;
}

namespace {
// ---- deploying ----

std::string release_id(const Manifest& m) {
  const std::time_t now = std::time(nullptr);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", std::gmtime(&now));
  // The manifest's own hash tells deploys within the same second apart.
  EVP_MD_CTX* md = EVP_MD_CTX_new();
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestInit_ex(md, EVP_sha256(), nullptr);
  EVP_DigestUpdate(md, m.text.data(), m.text.size());
  EVP_DigestFinal_ex(md, digest, &length);
  EVP_MD_CTX_free(md);
  char tag[16];
  std::snprintf(tag, sizeof tag, "%02x%02x%02x%02x", digest[0], digest[1], digest[2], digest[3]);
  return std::string(stamp) + "-" + tag;
}

// Points `link` at `target` atomically: a new link renamed over the old one.
core::Status swap_link(const fs::path& link, const fs::path& target) {
  std::error_code ec;
  const fs::path fresh = link.string() + ".new";
  fs::remove(fresh, ec);
  fs::create_directory_symlink(target, fresh, ec);
  if (ec) return make_error(fresh.string() + ": " + ec.message());
  fs::rename(fresh, link, ec);
  if (ec) return make_error(link.string() + ": " + ec.message());
  return core::ok_status();
}

// The shares of a deploy each step begins at (bundling starts at 0).
constexpr double check_share = 0.3, copy_share = 0.4, verify_share = 0.85, switch_share = 0.95;

core::Result<DeployResult> deploy_local(const fs::path& bundle, const Manifest& m,
                                        const fs::path& target, const std::string& given,
                                        const DeployProgress& progress) {
  std::error_code ec;
  const fs::path current = target / "current", previous = target / "previous";
  if (fs::exists(fs::symlink_status(current)) && !fs::is_symlink(fs::symlink_status(current)))
    return make_error(current.string() + " is not a link made by mrfs deploy; not touched");
  const fs::path releases = target / "releases";
  std::string id = release_id(m);
  for (int k = 2; fs::exists(releases / id); ++k) id = release_id(m) + "-" + std::to_string(k);
  const fs::path staging = releases / (id + ".staging");
  fs::remove_all(staging, ec);
  fs::create_directories(staging, ec);
  if (ec) return make_error(staging.string() + ": " + ec.message());
  auto fail = [&](const std::string& why) -> core::Result<DeployResult> {
    fs::remove_all(staging, ec);
    return make_error("deploy to " + given + ": " + why + " (current is untouched)");
  };
  if (auto s = copy_file_into(bundle / "manifest.json", staging / "manifest.json"); !s)
    return fail(s.error().message);
  for (size_t k = 0; k < m.files.size(); ++k) {
    const BundleFile& f = m.files[k];
    progress(copy_share + (verify_share - copy_share) * double(k) / double(m.files.size()),
             "copying " + f.path + " (" + std::to_string(k + 1) + "/" +
                 std::to_string(m.files.size()) + ")");
    if (auto s = copy_file_into(bundle / f.path, staging / f.path); !s) return fail(s.error().message);
  }
  progress(verify_share, "verifying every file on the target");
  if (auto v = verify_bundle(staging); !v) return fail(v.error().message);
  progress(switch_share, "switching current to the new release");
  fs::rename(staging, releases / id, ec);
  if (ec) return fail(ec.message());
  const fs::path old = fs::is_symlink(fs::symlink_status(current)) ? fs::read_symlink(current) : fs::path();
  if (auto s = swap_link(current, fs::path("releases") / id); !s) return fail(s.error().message);
  if (!old.empty())
    if (auto s = swap_link(previous, old); !s) core::log_warning(s.error().message);
  // Keep the releases the links name: `running` is what a `mrfs run --watch` still reads.
  const fs::path running = fs::is_symlink(fs::symlink_status(target / "running"))
                               ? fs::read_symlink(target / "running")
                               : fs::path();
  for (const auto& entry : fs::directory_iterator(releases, ec)) {
    const fs::path name = fs::path("releases") / entry.path().filename();
    if (name != fs::path("releases") / id && name != old && name != running)
      fs::remove_all(entry.path(), ec);
  }
  return DeployResult{given, "releases/" + id, m};
}

}  // namespace

core::Status mark_running(const fs::path& target, const fs::path& release) {
  std::error_code ec;
  const fs::path releases = fs::canonical(target / "releases", ec);
  if (ec || fs::canonical(release, ec).parent_path() != releases)
    return make_error(release.string() + " is not a release of " + target.string());
  return swap_link(target / "running", fs::path("releases") / release.filename());
}

namespace {
// ---- over ssh ----

std::string shell_quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

struct SshTarget {
  std::string destination;  // [user@]host
  std::string port = "22";
  std::string dir;
};

core::Result<SshTarget> parse_ssh_target(const std::string& url) {
  const std::string rest = url.substr(6);  // after ssh://
  const size_t slash = rest.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 >= rest.size())
    return make_error("--to: '" + url + "' is not ssh://[user@]host[:port]/dir");
  SshTarget t;
  std::string authority = rest.substr(0, slash);
  t.dir = rest.substr(slash);
  const size_t at = authority.rfind('@');
  const size_t colon = authority.find(':', at == std::string::npos ? 0 : at);
  if (colon != std::string::npos) {
    t.port = authority.substr(colon + 1);
    authority = authority.substr(0, colon);
    if (t.port.empty() || t.port.find_first_not_of("0123456789") != std::string::npos)
      return make_error("--to: '" + url + "': the port is not a number");
  }
  t.destination = authority;
  if (t.destination.empty() || t.destination.front() == '-')
    return make_error("--to: '" + url + "': no host");
  return t;
}

// Runs a shell command line; its standard output comes back (its errors go to ours).
core::Result<std::string> run_command(const std::string& command, const std::string& what) {
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return make_error(what + ": could not start a shell");
  std::string output;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) output.append(buffer, n);
  const int status = pclose(pipe);
  if (status == -1) return make_error(what + ": could not start a shell");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return make_error(what + " failed (exit status " +
                      std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
  return output;
}

core::Result<DeployResult> deploy_ssh(const fs::path& bundle, const Manifest& m,
                                      const std::string& url, const DeployProgress& progress) {
  auto t = parse_ssh_target(url);
  if (!t) return t.error();
  // The OpenSSH client, with options from MRFS_SSH (for keys and known hosts) if set.
  const char* env = std::getenv("MRFS_SSH");
  const std::string ssh = std::string(env && *env ? env : "ssh -o BatchMode=yes") + " -p " +
                          t.value().port + " " + shell_quoted(t.value().destination) + " ";
  const std::string id = release_id(m);
  const std::string dir = shell_quoted(t.value().dir);
  const std::string staging = "releases/" + id + ".staging";
  // 1. The manifest and its files, as a tar stream, into the staging folder.
  std::string files = "manifest.json";
  for (const BundleFile& f : m.files) files += " " + shell_quoted(f.path);
  // (A staging folder an interrupted deploy left behind is replaced, not added to.)
  const std::string unpack = "set -e; rm -rf " + dir + "/" + staging + "; mkdir -p " + dir + "/" +
                             staging + "; tar -xf - -C " + dir + "/" + staging;
  progress(copy_share, "copying " + std::to_string(m.files.size()) + " files to " + url);
  if (auto s = run_command("tar -C " + shell_quoted(bundle.string()) + " -cf - " + files + " | " +
                               ssh + shell_quoted(unpack),
                           "copying to " + url);
      !s)
    return s.error();
  // A release of the same bundle may be there already (redeployed): the new one gets -2, -3...
  // 2. Every hash checked there, no links, no unlisted file; then the links swapped.
  // The manifest is checked too: a run --watch on the target trusts it.
  auto manifest_sha = sha256_file(bundle / "manifest.json");
  if (!manifest_sha) return manifest_sha.error();
  std::string sums = manifest_sha.value() + "  manifest.json\n";
  for (const BundleFile& f : m.files) sums += f.sha256 + "  " + f.path + "\n";
  const std::string count = std::to_string(m.files.size() + 1);
  const std::string finish =
      "set -e; cd " + dir + "; s=" + staging +
      "; cleanup() { rm -rf \"$s\"; }; "
      "if [ -n \"$(find \"$s\" -type l)\" ] || [ \"$(find \"$s\" -type f | wc -l)\" != " + count +
      " ] || ! (cd \"$s\" && sha256sum --strict --quiet -c -); then cleanup; "
      "echo 'the copy on the target does not match the manifest' >&2; exit 3; fi; "
      "if [ -e current ] && [ ! -L current ]; then cleanup; echo 'current is not a link' >&2; "
      "exit 4; fi; "
      "id=" + id + "; k=2; while [ -e releases/$id ]; do id=" + id + "-$k; k=$((k+1)); done; "
      "mv \"$s\" releases/$id; old=$(readlink current || true); "
      "ln -sfn releases/$id current.new && mv -T current.new current; "
      "if [ -n \"$old\" ]; then ln -sfn \"$old\" previous.new && mv -T previous.new previous; fi; "
      "run=$(readlink running || true); "
      "for r in releases/*; do [ \"$r\" = releases/$id ] || [ \"$r\" = \"$old\" ] || "
      "[ \"$r\" = \"$run\" ] || rm -rf \"$r\"; done; echo releases/$id";
  const fs::path sums_file = fs::temp_directory_path() / ("mrfs-deploy-" + id + ".sha256");
  if (auto s = core::write_text_file_atomically(sums_file, sums); !s) return s.error();
  progress(verify_share, "verifying every file on " + url + " and switching current");
  const auto finished =
      run_command(ssh + shell_quoted(finish) + " < " + shell_quoted(sums_file.string()),
                  "verifying and swapping on " + url);
  std::error_code ec;
  fs::remove(sums_file, ec);
  if (!finished) return make_error(finished.error().message + " (current is untouched)");
  std::string release = finished.value();
  while (!release.empty() && (release.back() == '\n' || release.back() == '\r')) release.pop_back();
  if (release.rfind("releases/", 0) != 0)
    return make_error("deploying to " + url + ": the target answered '" + release +
                      "' where it names the new release");
  return DeployResult{url, release, m};
}
}  // namespace

core::Result<DeployResult> deploy(const fs::path& scene_or_bundle, const std::string& target,
                                  const DeployProgress& progress_or_none) {
  const DeployProgress progress =
      progress_or_none ? progress_or_none : [](double, const std::string&) {};
  fs::path bundle = scene_or_bundle;
  std::optional<fs::path> temporary;
  if (!core::is_folder(scene_or_bundle)) {
    progress(0.0, "bundling " + scene_or_bundle.string());
    temporary = fs::temp_directory_path() /
                ("mrfs-bundle-" + std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
    auto made = make_bundle(scene_or_bundle, *temporary);
    if (!made) return made.error();
    bundle = *temporary;
  }
  auto result = [&]() -> core::Result<DeployResult> {
    progress(check_share, "checking the bundle");
    auto manifest = verify_bundle(bundle);
    if (!manifest) return manifest.error();
    if (target.rfind("ssh://", 0) == 0) return deploy_ssh(bundle, manifest.value(), target, progress);
    return deploy_local(bundle, manifest.value(), target, target, progress);
  }();
  std::error_code ec;
  if (temporary) fs::remove_all(*temporary, ec);
  if (result) progress(1.0, "deployed " + result.value().release);
  return result;
}

}  // namespace mrfs::pipeline
