// Bundles (every referenced file, hashed) and deploys (verified on the target, swapped in
// atomically, refused without touching `current`).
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
  // Not JSON.
  const fs::path garbage = copy_of_good("garbage");
  std::ofstream(garbage / "manifest.json", std::ios::trunc) << "{\"format\": ";
  EXPECT_NE(refusal(garbage).find("manifest.json"), std::string::npos);
}

TEST(Deploy, SwapsCurrentAtomicallyKeepsPreviousAndRefusesBadBundlesWithoutTouchingIt) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  const fs::path target = dir / "headset";
  auto first = pipeline::deploy(scene, target.string());  // a scene: bundled on the way
  ASSERT_TRUE(first) << first.error().message;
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

}  // namespace
}  // namespace mrfs
