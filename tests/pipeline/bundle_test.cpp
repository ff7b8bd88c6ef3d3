// Bundles (every referenced file, hashed) and deploys (verified on the target, swapped in
// atomically, refused without touching `current`).
#include <algorithm>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/scene/components.h"
#include "engine/scene/scene_file.h"
#include "runtime/pipeline/bundle.h"
#include "tests/pipeline/demo_fixture.h"
#include "tests/support/test_support.h"

namespace mrfs {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

void flip_first_byte(const fs::path& file) {
  std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
  char c = 0;
  f.get(c);
  f.seekp(0);
  f.put(char(c ^ 0x01));
}

bool has_file(const pipeline::Manifest& m, const std::string& path) {
  for (const auto& f : m.files)
    if (f.path == path) return true;
  return false;
}

TEST(Bundle, HoldsEveryReferencedFileAtPathsInsideIt) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  auto m = pipeline::make_bundle(scene, dir / "bundle");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m.value().scene, "scene.mrscene");
  EXPECT_FALSE(fs::exists(dir / "bundle.partial"));
  // The glTF model brings its buffer and textures; the capture its metadata and frames.
  bool gltf = false, bin = false, texture = false;
  for (const auto& f : m.value().files) {
    gltf = gltf || f.path.ends_with("Cube.gltf");
    bin = bin || f.path.ends_with(".bin");
    texture = texture || f.path.ends_with(".png");
    EXPECT_EQ(f.sha256.size(), 64u);
    EXPECT_EQ(fs::file_size(dir / "bundle" / f.path), f.size);
  }
  EXPECT_TRUE(gltf && bin && texture);
  EXPECT_TRUE(has_file(m.value(), "capture/capture.json"));
  EXPECT_TRUE(has_file(m.value(), "capture/frame_000005.exr") ||
              has_file(m.value(), "capture/frame_0005.exr"));
  // The bundled scene loads from inside the bundle, and names nothing outside it.
  auto loaded = scene::load_scene(dir / "bundle/scene.mrscene");
  ASSERT_TRUE(loaded) << loaded.error().message;
  loaded.value().registry.view<scene::Mesh>().each([&](core::Entity, scene::Mesh& mesh) {
    if (mesh.asset.rfind("builtin:", 0) == 0) return;
    EXPECT_TRUE(pipeline::check_bundle_path(mesh.asset)) << mesh.asset;
    EXPECT_TRUE(fs::exists(dir / "bundle" / mesh.asset)) << mesh.asset;
  });
  loaded.value().registry.view<scene::CaptureBackground>().each(
      [&](core::Entity, scene::CaptureBackground& c) { EXPECT_EQ(c.capture, "capture"); });
  auto verified = pipeline::verify_bundle(dir / "bundle");
  ASSERT_TRUE(verified) << verified.error().message;
  const json doc = json::parse(core::read_text_file(dir / "bundle/manifest.json").value());
  EXPECT_EQ(doc["format"], "mrfs.bundle");
  EXPECT_EQ(doc["version"], 1);
  EXPECT_FALSE(doc["mrfs_version"].get<std::string>().empty());
}

TEST(Bundle, RefusesTamperedFilesEscapingPathsLinksAndUnlistedFiles) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  ASSERT_TRUE(pipeline::make_bundle(scene, dir / "good"));
  auto copy_of_good = [&](const std::string& name) {
    fs::copy(dir / "good", dir / name, fs::copy_options::recursive);
    return dir / name;
  };
  auto refusal = [](const fs::path& bundle) {
    auto v = pipeline::verify_bundle(bundle);
    return v ? std::string("accepted") : v.error().message;
  };
  // One byte changed.
  const fs::path tampered = copy_of_good("tampered");
  flip_first_byte(tampered / "capture/capture.json");
  EXPECT_NE(refusal(tampered).find("capture/capture.json has SHA-256"), std::string::npos)
      << refusal(tampered);
  // A file larger than the manifest says.
  const fs::path larger = copy_of_good("larger");
  std::ofstream(larger / "scene.mrscene", std::ios::app) << " ";
  EXPECT_NE(refusal(larger).find("the manifest says"), std::string::npos) << refusal(larger);
  // A manifest path with ../ in it.
  const fs::path escaping = copy_of_good("escaping");
  {
    json doc = json::parse(core::read_text_file(escaping / "manifest.json").value());
    doc["files"][0]["path"] = "../good/scene.mrscene";
    ASSERT_TRUE(core::write_text_file_atomically(escaping / "manifest.json", doc.dump()));
  }
  EXPECT_NE(refusal(escaping).find("leaves the bundle"), std::string::npos) << refusal(escaping);
  // An absolute path.
  const fs::path absolute = copy_of_good("absolute");
  {
    json doc = json::parse(core::read_text_file(absolute / "manifest.json").value());
    doc["scene"] = "/etc/passwd";
    ASSERT_TRUE(core::write_text_file_atomically(absolute / "manifest.json", doc.dump()));
  }
  EXPECT_NE(refusal(absolute).find("not a relative path"), std::string::npos) << refusal(absolute);
  // A link, even one the manifest lists with the right hash.
  const fs::path linked = copy_of_good("linked");
  fs::remove(linked / "scene.mrscene");
  fs::create_symlink(dir / "good/scene.mrscene", linked / "scene.mrscene");
  EXPECT_NE(refusal(linked).find("is a link"), std::string::npos) << refusal(linked);
  // A file the manifest does not list.
  const fs::path extra = copy_of_good("extra");
  std::ofstream(extra / "run_me.sh") << "#!/bin/sh\n";
  EXPECT_NE(refusal(extra).find("run_me.sh is not in the manifest"), std::string::npos);
  // A wrong JSON type in any field of the manifest names the field.
  const json good_manifest = json::parse(core::read_text_file(dir / "good/manifest.json").value());
  std::vector<std::pair<std::vector<std::string>, std::string>> fields = {
      {{"format"}, "format"}, {{"version"}, "version"}, {{"scene"}, "scene"}, {{"files"}, "files"},
      {{"files", "0", "path"}, "files[0]"}, {{"files", "0", "size"}, "files[0]"},
      {{"files", "0", "sha256"}, "files[0]"}};
  for (const auto& [at, named] : fields) {
    const fs::path wrong = copy_of_good("wrong_" + at.back());
    json doc = good_manifest;
    json* v = &doc;
    for (const std::string& k : at) v = k == "0" ? &(*v)[0] : &(*v)[k];
    *v = v->is_string() ? json(5) : json("five");
    ASSERT_TRUE(core::write_text_file_atomically(wrong / "manifest.json", doc.dump()));
    const std::string why = refusal(wrong);
    EXPECT_NE(why.find("manifest.json"), std::string::npos) << why;
    EXPECT_NE(why.find(named), std::string::npos) << named << ": " << why;
  }
  // Not JSON.
  const fs::path garbage = copy_of_good("garbage");
  std::ofstream(garbage / "manifest.json", std::ios::trunc) << "{\"format\": ";
  EXPECT_NE(refusal(garbage).find("manifest.json"), std::string::npos);
}

TEST(Deploy, SwapsCurrentAtomicallyKeepsPreviousAndRefusesBadBundlesWithoutTouchingIt) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  const fs::path target = dir / "headset";
  std::vector<std::pair<double, std::string>> steps;
  auto first = pipeline::deploy(scene, target.string(),  // a scene: bundled on the way
                                [&](double done, const std::string& step) { steps.push_back({done, step}); });
  ASSERT_TRUE(first) << first.error().message;
  // Progress: from 0 to 1, never back, through every step, each file copied named.
  ASSERT_GE(steps.size(), 5u + first.value().manifest.files.size());
  EXPECT_EQ(steps.front().first, 0.0);
  EXPECT_EQ(steps.back().first, 1.0);
  for (size_t i = 1; i < steps.size(); ++i) EXPECT_GE(steps[i].first, steps[i - 1].first) << steps[i].second;
  auto heard = [&](const std::string& what) {
    return std::any_of(steps.begin(), steps.end(), [&](auto& s) { return s.second.find(what) != std::string::npos; });
  };
  EXPECT_TRUE(heard("bundling"));
  EXPECT_TRUE(heard("checking the bundle"));
  EXPECT_TRUE(heard("copying scene.mrscene"));
  EXPECT_TRUE(heard("(1/" + std::to_string(first.value().manifest.files.size()) + ")"));
  EXPECT_TRUE(heard("verifying every file"));
  EXPECT_TRUE(heard("switching current"));
  EXPECT_TRUE(heard("deployed " + first.value().release));
  ASSERT_TRUE(fs::is_symlink(target / "current"));
  EXPECT_EQ(fs::read_symlink(target / "current"), first.value().release);
  EXPECT_TRUE(pipeline::verify_bundle(target / "current"));
  EXPECT_FALSE(fs::exists(target / "previous"));

  // Bad bundles are refused before `current` moves, and leave no staging behind.
  ASSERT_TRUE(pipeline::make_bundle(scene, dir / "good"));
  fs::copy(dir / "good", dir / "bad", fs::copy_options::recursive);
  flip_first_byte(dir / "bad/scene.mrscene");
  auto bad = pipeline::deploy(dir / "bad", target.string());
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("SHA-256"), std::string::npos) << bad.error().message;
  fs::copy(dir / "good", dir / "linked", fs::copy_options::recursive);
  fs::remove(dir / "linked/scene.mrscene");
  fs::create_symlink(dir / "good/scene.mrscene", dir / "linked/scene.mrscene");
  EXPECT_FALSE(pipeline::deploy(dir / "linked", target.string()));
  EXPECT_EQ(fs::read_symlink(target / "current"), first.value().release);
  for (const auto& e : fs::directory_iterator(target / "releases"))
    EXPECT_EQ(e.path().string().find(".staging"), std::string::npos) << e.path();

  // A good one becomes current; the one before is kept as previous.
  auto second = pipeline::deploy(dir / "good", target.string());
  ASSERT_TRUE(second) << second.error().message;
  EXPECT_EQ(fs::read_symlink(target / "current"), second.value().release);
  EXPECT_EQ(fs::read_symlink(target / "previous"), first.value().release);
  // A third removes the oldest release.
  auto third = pipeline::deploy(dir / "good", target.string());
  ASSERT_TRUE(third) << third.error().message;
  EXPECT_FALSE(fs::exists(target / first.value().release));
  EXPECT_EQ(fs::read_symlink(target / "previous"), second.value().release);
  // A `current` that mrfs did not make is left alone.
  const fs::path other = dir / "other";
  fs::create_directories(other / "current");
  auto refused = pipeline::deploy(dir / "good", other.string());
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("not a link"), std::string::npos);
}

// A real OpenSSH server on 127.0.0.1 with throwaway host and client keys, stopped at the end.
class LoopbackSshd {
 public:
  explicit LoopbackSshd(const fs::path& dir) : dir_(dir) {
    std::string out;
    for (const char* key : {"host_key", "client_key"})
      EXPECT_EQ(test::run_command("ssh-keygen -q -t ed25519 -N '' -f " + (dir / key).string(), out), 0)
          << out;
    fs::copy_file(dir / "client_key.pub", dir / "authorized_keys");
    fs::create_directories("/run/sshd");  // sshd's privilege separation folder
    port_ = free_port();
    const std::string config =
        "Port " + std::to_string(port_) + "\nListenAddress 127.0.0.1\nHostKey " +
        (dir / "host_key").string() + "\nAuthorizedKeysFile " + (dir / "authorized_keys").string() +
        "\nPidFile " + (dir / "sshd.pid").string() +
        "\nUsePAM no\nStrictModes no\nPermitRootLogin yes\nPasswordAuthentication no\n"
        "KbdInteractiveAuthentication no\n";
    EXPECT_TRUE(core::write_text_file_atomically(dir / "sshd_config", config));
    started_ = test::run_command("/usr/sbin/sshd -f " + (dir / "sshd_config").string() + " -E " +
                                     (dir / "sshd.log").string(),
                                 out) == 0;
    EXPECT_TRUE(started_) << "sshd: " << out;
    ssh_ = "ssh -i " + (dir / "client_key").string() +
           " -o BatchMode=yes -o StrictHostKeyChecking=no -o UserKnownHostsFile=/dev/null"
           " -o LogLevel=ERROR";
  }
  ~LoopbackSshd() {
    std::string out;
    if (started_) test::run_command("kill $(cat " + (dir_ / "sshd.pid").string() + ")", out);
  }
  int port() const { return port_; }
  const std::string& ssh_command() const { return ssh_; }  // for MRFS_SSH

 private:
  static int free_port() {
    const int s = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t n = sizeof a;
    getsockname(s, reinterpret_cast<sockaddr*>(&a), &n);
    close(s);
    return ntohs(a.sin_port);
  }
  fs::path dir_;
  int port_ = 0;
  bool started_ = false;
  std::string ssh_;
};

TEST(Deploy, OverSshToARealSshdVerifiesOnTheTargetAndSwapsCurrent) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  ASSERT_TRUE(pipeline::make_bundle(scene, dir / "good"));
  LoopbackSshd sshd(dir);
  setenv("MRFS_SSH", sshd.ssh_command().c_str(), 1);
  const char* user = std::getenv("USER");
  const fs::path target = dir / "headset";
  const std::string url = "ssh://" + std::string(user && *user ? user : "root") +
                          "@127.0.0.1:" + std::to_string(sshd.port()) + target.string();
  auto first = pipeline::deploy(dir / "good", url);
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(fs::read_symlink(target / "current"), first.value().release);
  EXPECT_TRUE(pipeline::verify_bundle(target / "current"));
  // The same bundle again: a release of its own beside the first, which becomes previous.
  auto second = pipeline::deploy(dir / "good", url);
  ASSERT_TRUE(second) << second.error().message;
  EXPECT_NE(second.value().release, first.value().release);
  EXPECT_EQ(fs::read_symlink(target / "current"), second.value().release);
  EXPECT_EQ(fs::read_symlink(target / "previous"), first.value().release);
  // A bundle changed after it was made is refused here, before anything is copied.
  fs::copy(dir / "good", dir / "bad", fs::copy_options::recursive);
  flip_first_byte(dir / "bad/scene.mrscene");
  EXPECT_FALSE(pipeline::deploy(dir / "bad", url));
  // A copy damaged on the way (a link that flips a bit of the manifest, the tar stream's first
  // file) fails the hash check on the target, which keeps its current release.
  const std::string flaky = (dir / "flaky_ssh.sh").string();
  ASSERT_TRUE(core::write_text_file_atomically(
      flaky, "case \"$*\" in *'tar -xf'*) python3 -c 'import sys; d = bytearray(sys.stdin.buffer."
             "read()); d[520] ^= 1; sys.stdout.buffer.write(d)' | " + sshd.ssh_command() +
             " \"$@\";; *) exec " + sshd.ssh_command() + " \"$@\";; esac\n"));
  setenv("MRFS_SSH", ("sh " + flaky).c_str(), 1);
  auto damaged = pipeline::deploy(dir / "good", url);
  ASSERT_FALSE(damaged);
  EXPECT_NE(damaged.error().message.find("current is untouched"), std::string::npos)
      << damaged.error().message;
  EXPECT_EQ(fs::read_symlink(target / "current"), second.value().release);
  setenv("MRFS_SSH", sshd.ssh_command().c_str(), 1);
  // A target whose `current` mrfs did not make is left alone.
  fs::create_directories(dir / "other/current");
  auto refused = pipeline::deploy(dir / "good", "ssh://127.0.0.1:" + std::to_string(sshd.port()) +
                                                    (dir / "other").string());
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("current is untouched"), std::string::npos)
      << refused.error().message;
  EXPECT_TRUE(fs::is_directory(dir / "other/current"));
  EXPECT_EQ(fs::read_symlink(target / "current"), second.value().release);
  unsetenv("MRFS_SSH");
}

}  // namespace
}  // namespace mrfs
