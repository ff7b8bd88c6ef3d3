// `mrfs run`'s loop in process: frames out, run.json, stopping, bounded memory, live swaps.
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/scene/scene_file.h"
#include "runtime/pipeline/bundle.h"
#include "runtime/pipeline/run_loop.h"
#include "tests/pipeline/demo_fixture.h"
#include "tests/support/test_support.h"

namespace mrfs {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

pipeline::RunOptions small_run(const fs::path& scene, const fs::path& out) {
  pipeline::RunOptions o;
  o.scene = scene;
  o.out = out;
  o.width_px = 48;
  o.height_px = 28;
  o.motion = motion::FlowMethod::none;
  o.realtime = false;
  o.status_line = false;
  return o;
}

json read_json(const fs::path& path) {
  auto text = core::read_text_file(path);
  EXPECT_TRUE(text) << path;
  return text ? json::parse(text.value()) : json();
}

TEST(RunLoop, SyntheticCaptureForNFramesWritesRunJsonAndBothEyesPanels) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  pipeline::RunOptions o = small_run(scene, dir / "out");
  o.source = "synthetic:" + (test::source_dir() / "content/synthetic/moving_desk.mrscene").string();
  o.schedule.focus_D = {3.0, 1.75, 0.5};
  o.accum_grid = 1;
  o.motion = motion::FlowMethod::dis;
  o.gaze = "sim:1.5,0.1,0.05";
  o.frames = 4;
  auto r = pipeline::run(test::gpu_context(), o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().frames, 4);
  const json stats = read_json(dir / "out/run.json");
  for (const char* key : {"frames", "dropped", "fps", "device", "size", "stages", "latency_ms"})
    EXPECT_TRUE(stats.contains(key)) << key;
  EXPECT_EQ(stats["frames"], 4);
  EXPECT_EQ(stats["size"], "48x28");
  EXPECT_EQ(stats["motion"], "dis");
  EXPECT_GT(stats["fps"].get<double>(), 0);
  for (const char* stage : {"capture", "motion", "render_mix", "decompose", "sink"}) {
    ASSERT_TRUE(stats["stages"].contains(stage)) << stage;
    EXPECT_GT(stats["stages"][stage]["ms_p50"].get<double>(), 0) << stage;
    EXPECT_GE(stats["stages"][stage]["ms_p95"].get<double>(),
              stats["stages"][stage]["ms_p50"].get<double>());
  }
  EXPECT_GT(stats["stages"]["render_mix"]["gpu_ms_p50"].get<double>(), 0);
  EXPECT_GT(stats["latency_ms"]["p50"].get<double>(), 0);
  EXPECT_EQ(stats["stages"]["decompose"]["samples"], 8);  // both eyes, every frame
  for (int f = 0; f < 4; ++f)
    for (const char* eye : {"left", "right"}) {
      char name[64];
      std::snprintf(name, sizeof name, "%s_frame_%06d_panel1.png", eye, f);
      EXPECT_TRUE(fs::exists(dir / "out" / name)) << name;
    }
  EXPECT_EQ(read_json(dir / "out/frames.json")["frames"].size(), 8u);
  test::expect_no_validation_errors();
}

TEST(RunLoop, AStopEndsTheRunAfterTheCurrentFrameWithEverythingWritten) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  std::atomic<bool> stop{false};
  pipeline::RunOptions o = small_run(scene, dir / "out");  // the scene's capture, looping
  o.stop = &stop;
  o.on_frame = [&](int shown) {
    if (shown == 3) stop = true;  // as the SIGINT handler does
  };
  auto r = pipeline::run(test::gpu_context(), o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().frames, 3);
  const json stats = read_json(dir / "out/run.json");
  EXPECT_EQ(stats["ended_by"], "signal");
  EXPECT_EQ(stats["frames"], 3);
  EXPECT_EQ(stats["sources"][0]["source"].get<std::string>().rfind("playback:", 0), 0u);
  EXPECT_EQ(read_json(dir / "out/frames.json")["frames"].size(), 6u);
}

TEST(RunLoop, MemoryStaysFlatOverALongRun) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  pipeline::RunOptions o = small_run(scene, {});
  o.sink = "null";
  o.stats = dir / "run.json";
  o.width_px = 32;
  o.height_px = 19;
  o.frames = 150;
  auto r = pipeline::run(test::gpu_context(), o);
  ASSERT_TRUE(r) << r.error().message;
  const json rss = read_json(dir / "run.json")["rss"];
  double at_30 = 0, at_150 = 0;
  for (const auto& s : rss) {
    if (s["frame"] == 30) at_30 = s["rss_mb"];
    if (s["frame"] == 150) at_150 = s["rss_mb"];
  }
  ASSERT_GT(at_30, 0);
  EXPECT_LT(at_150, at_30 * 1.10) << "RSS " << at_30 << " MB after 30 frames, " << at_150
                                  << " MB after 150";
}

TEST(RunLoop, NamesWhatIsWrongWithItsOptions) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  auto error_of = [&](auto&& change) {
    pipeline::RunOptions o = small_run(scene, dir / "out");
    o.frames = 1;
    change(o);
    auto r = pipeline::run(test::gpu_context(), o);
    return r ? std::string("no error") : r.error().message;
  };
  EXPECT_NE(error_of([](auto& o) { o.source = "usb:cam"; }).find("--source"), std::string::npos);
  EXPECT_NE(error_of([](auto& o) { o.source = "playback:"; }).find("names no target"),
            std::string::npos);
  EXPECT_NE(error_of([](auto& o) { o.sink = "hdmi"; }).find("--sink"), std::string::npos);
  EXPECT_NE(error_of([](auto& o) { o.gaze = "sim:near"; }).find("sim:D"), std::string::npos);
  EXPECT_NE(error_of([](auto& o) { o.gaze = "trace:/no/such.csv"; }).find("/no/such.csv"),
            std::string::npos);
  EXPECT_NE(error_of([&](auto& o) { o.scene = dir / "missing.mrscene"; }).find("missing.mrscene"),
            std::string::npos);
}

// Flips one byte of a file.
void tamper(const fs::path& file) {
  std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(0);
  char c = 0;
  f.get(c);
  f.seekp(0);
  f.put(char(c ^ 0x20));
}

TEST(RunLoop, WatchSwapsInAGoodDeployAndKeepsRunningTheOldSceneOverABadOne) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  const fs::path target = dir / "headset";
  auto first = pipeline::deploy(scene, target.string());
  ASSERT_TRUE(first) << first.error().message;
  // The new scene: the demo with its volume centred elsewhere.
  auto b = scene::load_scene(scene);
  ASSERT_TRUE(b);
  b.value().registry.view<scene::DisplayLayout>().each(
      [](core::Entity, scene::DisplayLayout& d) { d.center_D = 2.5; });
  ASSERT_TRUE(scene::save_scene(scene.parent_path() / "desk_b.mrscene", b.value()));
  auto bundle = pipeline::make_bundle(scene.parent_path() / "desk_b.mrscene", dir / "bundle_b");
  ASSERT_TRUE(bundle) << bundle.error().message;

  std::atomic<bool> stop{false};
  pipeline::RunOptions o = small_run(target / "current", dir / "out");
  o.watch = target;
  o.watch_interval_ms = 0;
  o.stop = &stop;
  std::string bad_release;
  o.on_frame = [&](int shown) {
    if (shown == 1) {
      // A copy that went bad on the headset: `current` names it, but a byte differs.
      const fs::path bad = target / "releases/bad";
      fs::copy(dir / "bundle_b", bad, fs::copy_options::recursive);
      tamper(bad / "scene.mrscene");
      fs::remove(target / "current");
      fs::create_directory_symlink("releases/bad", target / "current");
    }
    if (shown == 3) {
      auto good = pipeline::deploy(dir / "bundle_b", target.string());
      ASSERT_TRUE(good) << good.error().message;
    }
    if (shown == 5) stop = true;
  };
  auto r = pipeline::run(test::gpu_context(), o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().frames, 5);        // never stopped by the bad bundle
  EXPECT_EQ(r.value().scene_swaps, 1);   // the good one only
  EXPECT_EQ(read_json(dir / "out/run.json")["scene_swaps"], 1);
}

}  // namespace
}  // namespace mrfs
