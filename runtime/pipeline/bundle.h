// Scene bundles and deploying them to a headset.
//
// A bundle is a folder that holds a scene and everything it references, at paths inside it:
//   manifest.json     {"format": "mrfs.bundle", "version": 1, "mrfs_version", "scene",
//                      "files": [{"path", "size", "sha256"}, ...]}
//   scene.mrscene     the scene, its references rewritten to the files below
//   assets/<k>-<name>/ each glTF model with its buffers and images, each texture
//   capture/          the CaptureBackground's recording (capture.json with the lens schedule
//                     it was made with, and its frames)
// The display layout travels inside the scene (its DisplayLayout component).
//
// A bundle is data only: nothing in it is ever executed. Reading one refuses paths that are
// absolute or contain `..`, links anywhere in it, files the manifest does not list, and files
// whose size or SHA-256 differ from the manifest.
//
// A deploy target is a folder on the headset (or reached over ssh) holding
//   releases/<id>/    one verified bundle per deploy
//   current -> releases/<id>    the running one (a link, replaced atomically by rename)
//   previous -> releases/<id>   the one before
//   running -> releases/<id>    the one `mrfs run --watch` reads (kept until it moves on)
// A deploy copies into releases/<id>.staging, verifies every hash there, renames it into
// releases/<id>, then swaps `current` (and `previous`); other releases are removed. A failed
// deploy leaves `current` untouched.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "engine/core/result.h"

namespace mrfs::pipeline {

inline constexpr int bundle_format_version = 1;

struct BundleFile {
  std::string path;  // relative, '/'-separated
  uint64_t size = 0;
  std::string sha256;  // lowercase hex
};

struct Manifest {
  int version = bundle_format_version;
  std::string mrfs_version;
  std::string scene;  // relative path of the .mrscene
  std::vector<BundleFile> files;
  std::string text;  // manifest.json as read or written
};

// SHA-256 of a file's bytes, lowercase hex.
core::Result<std::string> sha256_file(const std::filesystem::path& path);

// Whether a manifest path stays inside the bundle: relative, no `..`, no empty part.
core::Status check_bundle_path(const std::string& path);

// Writes the bundle of `scene` to `out` (built beside it and renamed into place).
core::Result<Manifest> make_bundle(const std::filesystem::path& scene,
                                   const std::filesystem::path& out);

// Reads manifest.json of the bundle at `dir` and checks every file against it (see above).
core::Result<Manifest> verify_bundle(const std::filesystem::path& dir);

struct DeployResult {
  std::string target;   // as given
  std::string release;  // releases/<id> on the target
  Manifest manifest;
};

// Marks `release` (a folder under target/releases) as the one a running loop reads, as the
// link target/running: deploys keep it besides `current` and `previous`.
core::Status mark_running(const std::filesystem::path& target,
                          const std::filesystem::path& release);

// Deploys a scene (bundled first) or a bundle folder to `target`: a local folder or
// ssh://[user@]host[:port]/dir (through the system's OpenSSH client; the headset needs only a
// POSIX shell, tar and sha256sum).
// `progress` (if set) hears each step with the share of the deploy done before it, 0 to 1:
// bundling, checking the bundle, copying (file by file to a folder), verifying on the target,
// switching `current`. It is called on the deploying thread.
using DeployProgress = std::function<void(double done, const std::string& step)>;
core::Result<DeployResult> deploy(const std::filesystem::path& scene_or_bundle,
                                  const std::string& target, const DeployProgress& progress = {});

}  // namespace mrfs::pipeline
