// The capture-rig verbs end to end: record (synthetic), a recording killed mid-way, calibrate
// lens, signal. (record from an Aravis camera and bench capture are in rig/aravis_test.cpp,
// which owns the GigE port.)
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <thread>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/image/exr_io.h"
#include "runtime/rig/capture_folder.h"
#include "runtime/rig/playback_source.h"
#include "tests/support/test_support.h"

namespace mrfs {
namespace {
namespace fs = std::filesystem;

std::string mrfs(const std::string& args) {
  return test::binary_path().string() + " " + args;
}

std::string scene() {
  return (test::source_dir() / "content/synthetic/moving_desk.mrscene").string();
}

double max_difference(const image::Image& a, const image::Image& b) {
  double d = 0;
  for (size_t i = 0; i < a.pixels.size() && i < b.pixels.size(); ++i)
    d = std::max(d, double(std::abs(a.pixels[i] - b.pixels[i])));
  return d;
}

TEST(RigCli, RecordsASyntheticFocalStackVideoWithGroundTruth) {
  const fs::path out = test::temp_dir() / "synthetic";
  std::string log;
  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " + mrfs("record --source synthetic:" + scene() +
                                            " --frames 4 --focus 3,0.7 --size 128x76 --accum-grid 3"
                                            " --out " +
                                            out.string()),
                log),
            0)
      << log;
  EXPECT_NE(log.find("recorded 4 frames"), std::string::npos) << log;
  auto capture = rig::load_capture(out);
  ASSERT_TRUE(capture) << capture.error().message;
  const rig::Capture& c = capture.value();
  ASSERT_EQ(c.frames.size(), 4u);
  EXPECT_EQ(c.width, 128);
  EXPECT_EQ(c.stack_size, 2u);
  EXPECT_EQ(c.source, "synthetic:" + scene());
  EXPECT_NE(c.source_info_json.find("accumulation buffer"), std::string::npos);
  // Alternating sweeps: 3, 0.7, then 0.7, 3.
  EXPECT_DOUBLE_EQ(c.frames[0].focus_D, 3.0);
  EXPECT_DOUBLE_EQ(c.frames[2].focus_D, 0.7);
  EXPECT_EQ(c.frames[1].timestamp_ns - c.frames[0].timestamp_ns, 33'333'333);
  ASSERT_EQ(c.ground_truth.size(), 2u);
  auto truth = image::read_exr_stack(out / c.ground_truth[0].file);
  ASSERT_TRUE(truth) << truth.error().message;
  ASSERT_EQ(truth.value().size(), 2u);
  EXPECT_DOUBLE_EQ(truth.value().focus_D[1], 0.7);
  // The stack's last frame shows the ground truth's instant, at a settled lens: the same image.
  // Its first frame is 33 ms older and the content moved: it differs from the ground truth.
  const image::Image last = image::to_rgb(rig::read_capture_frame(c, 1).value());
  const image::Image first = image::to_rgb(rig::read_capture_frame(c, 0).value());
  EXPECT_LT(max_difference(last, truth.value().images[1]), 1e-4);
  EXPECT_GT(max_difference(first, truth.value().images[0]), 0.05);
  // Every frame carries the scene's true depth (Z, metres) beside its colour, and its colour
  // reads back opaque (Z is not alpha).
  for (size_t i = 0; i < c.frames.size(); ++i) {
    auto depth = rig::read_capture_depth(c, i);
    ASSERT_TRUE(depth) << depth.error().message;
    ASSERT_EQ(depth.value().width, 128);
    size_t finite = 0;
    for (float z : depth.value().pixels) finite += std::isfinite(z) && z > 0.05f && z < 100.0f;
    EXPECT_GT(finite, depth.value().pixels.size() / 2) << i;
    EXPECT_EQ(rig::read_capture_frame(c, i).value().at(5, 5, 3), 1.0f);
  }
  // Recording over it is refused.
  ASSERT_NE(test::run_command(mrfs("record --source synthetic:" + scene() +
                                   " --frames 1 --size 128x76 --out " + out.string()),
                              log),
            0);
  EXPECT_NE(log.find("already holds a capture"), std::string::npos) << log;
}

double mean_difference(const image::Image& a, const image::Image& b) {
  double d = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < 3; ++c) d += std::abs(a.at(x, y, c) - b.at(x, y, c));
  return d / (3.0 * a.width * a.height);
}

TEST(RigCli, PlayCompensatesTheCaptureStackForMotion) {
  const fs::path dir = test::temp_dir();
  std::string log;
  ASSERT_EQ(test::run_command(mrfs("record --source synthetic:" + scene() +
                                   " --frames 6 --focus 3,2,1 --size 192x112 --accum-grid 3"
                                   " --out " +
                                   (dir / "capture").string()),
                              log),
            0)
      << log;
  // A scene over that recording, at its second stack's last frame, with something virtual.
  std::ofstream(dir / "s.mrscene") << R"({"format": "mrscene", "version": 1, "entities": [
      {"id": 0, "components": {"RigCamera": {"eye": "left"}}},
      {"id": 1, "components": {"CaptureBackground": {"capture": "capture", "frame": 5}}},
      {"id": 2, "components": {"Transform": {"translation": [0.3, 0.2, -2], "scale": [0.1, 0.1, 0.1]},
                               "Mesh": {"asset": "builtin:sphere"}, "VirtualContent": {}}}]})";
  const auto c = rig::load_capture(dir / "capture").value();
  const auto truth = image::read_exr_stack(dir / "capture" / c.ground_truth[1].file).value();
  std::map<std::string, double> error;
  // --motion none, and the default for a video of sweeps: PatchMatch.
  for (const std::string method : {"none", "patchmatch"}) {
    const fs::path out = dir / method;
    ASSERT_EQ(
        test::run_command("MRFS_VALIDATION=1 " + mrfs("play " + (dir / "s.mrscene").string() +
                                                      " --out " + out.string() + " --size 192x112" +
                                                      (method == "none" ? " --motion none" : "")),
                          log),
        0)
        << log;
    const auto doc = nlohmann::json::parse(core::read_text_file(out / "play.json").value());
    EXPECT_EQ(doc["capture_stack"]["frames"], nlohmann::json::array({3, 5}));
    EXPECT_EQ(doc["capture_stack"]["motion"], method);
    auto stack = image::read_exr_stack(out / "capture_stack.exr");
    ASSERT_TRUE(stack) << stack.error().message;
    ASSERT_EQ(stack.value().size(), 3u);
    EXPECT_DOUBLE_EQ(stack.value().focus_D[0], 3.0);  // near first
    // Frame 5 (3 D, the alternating sweep's last) is the instant shown: as captured.
    EXPECT_LT(mean_difference(stack.value().images[0], truth.images[0]), 1e-4);
    error[method] = mean_difference(stack.value().images[1], truth.images[1]) +
                    mean_difference(stack.value().images[2], truth.images[2]);
  }
  EXPECT_LT(error["patchmatch"], 0.75 * error["none"])
      << error["patchmatch"] << " vs " << error["none"];
  EXPECT_NE(test::run_command(mrfs("play " + (dir / "s.mrscene").string() + " --out " +
                                   (dir / "bad").string() + " --motion sideways"),
                              log),
            0);
  EXPECT_NE(log.find("not none, patchmatch"), std::string::npos) << log;
}

// A scene mixed with the depth recorded with its synthetic capture: a virtual plane far
// behind the scene's content is hidden wherever the recorded depth is nearer.
TEST(RigCli, PlayMixesWithTheCapturesRecordedDepth) {
  const fs::path dir = test::temp_dir();
  std::string log;
  ASSERT_EQ(test::run_command(mrfs("record --source synthetic:" + scene() +
                                   " --frames 2 --focus 3,1 --size 128x76 --accum-grid 3"
                                   " --out " +
                                   (dir / "capture").string()),
                              log),
            0)
      << log;
  std::ofstream(dir / "s.mrscene") << R"({"format": "mrscene", "version": 1, "entities": [
      {"id": 0, "components": {"RigCamera": {"eye": "left"}}},
      {"id": 1, "components": {"CaptureBackground": {"capture": "capture", "frame": 1},
                               "RealDepth": {"source": "capture", "mix": "phantom"}}},
      {"id": 2, "components": {"Transform": {"translation": [0, 0, -9], "scale": [40, 40, 1]},
                               "Mesh": {"asset": "builtin:plane"}, "VirtualContent": {},
                               "Material": {"base_color": [1, 0, 1, 1]}}}]})";
  const fs::path out = dir / "out";
  ASSERT_EQ(test::run_command("MRFS_VALIDATION=1 " + mrfs("play " + (dir / "s.mrscene").string() +
                                                          " --out " + out.string() +
                                                          " --size 128x76"),
                              log),
            0)
      << log;
  const auto doc = nlohmann::json::parse(core::read_text_file(out / "play.json").value());
  EXPECT_EQ(doc["eyes"][0]["mix"]["real_depth_source"], "capture");
  auto used = image::read_exr(out / "left_real_depth.exr");
  ASSERT_TRUE(used) << used.error().message;
  const auto c = rig::load_capture(dir / "capture").value();
  const image::Image recorded = rig::read_capture_depth(c, 1).value();
  // The map play used is the recorded one (Z channel, through diopters) at the same size.
  const int z = used.value().channel_names[0] == "Z" ? 0 : 1;
  size_t same = 0, hidden = 0;
  auto stack = image::read_exr_stack(out / "left_stack.exr").value();
  for (int y = 0; y < 76; ++y)
    for (int x = 0; x < 128; ++x) {
      const float a = recorded.at(x, y, 0), b = used.value().image.at(x, y, z);
      same += std::abs(a - b) <= 1e-5f * a || (!std::isfinite(a) && !std::isfinite(b));
      hidden += recorded.at(x, y, 0) < 8.0f && stack.images[0].at(x, y, 3) == 0.0f;
    }
  EXPECT_EQ(same, size_t(128 * 76));
  EXPECT_GT(hidden, size_t(128 * 76 / 2));  // the real scene is nearer than 9 m almost everywhere
}

TEST(RigCli, ARecordingKilledMidwayStillPlaysBack) {
  const fs::path out = test::temp_dir() / "killed";
  const std::string command = mrfs("record --source synthetic:" + scene() +
                                   " --frames 400 --size 96x56 --accum-grid 2"
                                   " --no-ground-truth --out " +
                                   out.string()) +
                              " > /dev/null 2>&1";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", ("exec " + command).c_str(), nullptr);
    ::_exit(127);
  }
  // Kill it once a few frames are listed: it is then in the middle of rendering or writing.
  size_t listed = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (listed < 3 && std::chrono::steady_clock::now() < deadline) {
    auto c = rig::load_capture(out);
    if (c) listed = c.value().frames.size();
    // Polled, not spun: the recorder needs the cores.
    else std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_GE(listed, 3u) << "the recording did not get going";
  auto source = rig::PlaybackSource::open(out, {.realtime = false});
  ASSERT_TRUE(source) << source.error().message;
  ASSERT_TRUE(source.value()->start());
  size_t played = 0;
  while (!source.value()->finished()) {
    auto f = source.value()->next_frame(std::chrono::milliseconds(0));
    ASSERT_TRUE(f) << f.error().message;
    ++played;
  }
  EXPECT_GE(played, listed);
  EXPECT_LT(played, 400u);
}

TEST(RigCli, CalibrateLensRecoversASimulatedResponseTime) {
  const fs::path dir = test::temp_dir();
  std::string log;
  ASSERT_EQ(
      test::run_command(mrfs("calibrate lens --simulate --response-ms 3.2 --noise 0.03"
                             " --save-images " +
                             (dir / "laser").string() + " --out " + (dir / "sim.json").string()),
                        log),
      0)
      << log;
  const size_t at = log.find("response time: ");
  ASSERT_NE(at, std::string::npos) << log;
  EXPECT_NEAR(std::stod(log.substr(at + 15)), 3.2, 0.25) << log;
  EXPECT_NE(log.find(" ms"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "sim.png"));
  // The saved images calibrate the same way through --images.
  ASSERT_EQ(test::run_command(mrfs("calibrate lens --images " + (dir / "laser").string()), log), 0)
      << log;
  const size_t again = log.find("response time: ");
  ASSERT_NE(again, std::string::npos);
  EXPECT_NEAR(std::stod(log.substr(again + 15)), 3.2, 0.25);
  auto json = core::read_text_file(dir / "laser" / "lens_calibration.json");
  ASSERT_TRUE(json);
  EXPECT_NEAR(nlohmann::json::parse(json.value())["response_ms"].get<double>(), 3.2, 0.25);
  // The rig uses it: the signal's trigger phase follows the calibration.
  ASSERT_EQ(test::run_command(mrfs("signal --out " + (dir / "signal").string() + " --calibration " +
                                   (dir / "laser/lens_calibration.json").string()),
                              log),
            0)
      << log;
  auto schedule = core::read_text_file(dir / "signal" / "schedule.json");
  ASSERT_TRUE(schedule);
  const auto j = nlohmann::json::parse(schedule.value());
  EXPECT_NEAR(j["trigger_phase_ms"].get<double>(), 3.2, 0.25);
  EXPECT_DOUBLE_EQ(j["trigger_phase_ms"].get<double>(), j["lens"]["response_ms"].get<double>());
  EXPECT_TRUE(fs::exists(dir / "signal" / "signal.png"));
  EXPECT_GT(fs::file_size(dir / "signal" / "drive.bin"), 1000u);
  // No images: a clear error.
  EXPECT_NE(test::run_command(mrfs("calibrate lens --images " + (dir / "nothing").string()), log),
            0);
  EXPECT_NE(log.find("not a folder"), std::string::npos) << log;
}

}  // namespace
}  // namespace mrfs

namespace mrfs {
namespace {

TEST(MotionCli, EvalMotionScoresEveryMethodAgainstTheGroundTruth) {
  const fs::path dir = test::temp_dir();
  std::string log;
  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " +
                    mrfs("eval motion " + scene() +
                         " --size 96x56 --focal-images 2 --intervals 0.5 --stacks 1"
                         " --accum-grid 2 --timing-sizes 48x28 --keyboard " +
                         (test::shared_data_dir() / "focalstack-keyboard").string() + " --json " +
                         (dir / "motion.json").string() + " --report " + (dir / "report").string()),
                log),
            0)
      << log;
  const auto doc = nlohmann::json::parse(core::read_text_file(dir / "motion.json").value());
  ASSERT_EQ(doc["conditions"].size(), 1u);
  const auto& c = doc["conditions"][0];
  EXPECT_EQ(c["scene"], "moving_desk");
  EXPECT_EQ(c["focal_images"], 2);
  for (const char* m : {"none", "patchmatch", "dis", "farneback"})
    for (const char* k : {"psnr_mean", "psnr_std", "ssim_mean", "ssim_std"})
      EXPECT_TRUE(c[m][k].is_number()) << m << " " << k;
  // The scene moves: compensation beats none.
  EXPECT_GT(c["patchmatch"]["psnr_mean"].get<double>(), c["none"]["psnr_mean"].get<double>());
  // Every image of the shaken keyboard sweep comes closer to its unshaken one.
  const auto& k = doc["keyboard_shake"]["methods"];
  ASSERT_EQ(k["patchmatch"]["per_image"].size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const auto &pm = k["patchmatch"]["per_image"][i], &none = k["none"]["per_image"][i];
    EXPECT_GT(pm["psnr"].get<double>(), none["psnr"].get<double>()) << i;
    EXPECT_GT(pm["ssim"].get<double>(), none["ssim"].get<double>()) << i;
  }
  EXPECT_TRUE(k["patchmatch"]["every_image_closer"].get<bool>());
  // The sweep breathes: its first image is a few per cent smaller than the last.
  EXPECT_LT(doc["keyboard_shake"]["breathing_scale"][0].get<double>(), 0.99);
  ASSERT_EQ(doc["timing"].size(), 1u);
  EXPECT_GT(doc["timing"][0]["patchmatch"]["flow_ms"].get<double>(), 0.0);
  for (const char* f : {"report.md", "fig8_psnr.png", "fig8_ssim.png", "fig8_timing.png"})
    EXPECT_TRUE(fs::exists(dir / "report" / f)) << f;

  // Without PatchMatch among the methods the report has no PatchMatch times to plot, and says
  // so by an empty plot rather than reading what is not there.
  ASSERT_EQ(test::run_command(mrfs("eval motion " + scene() +
                                   " --size 48x28 --focal-images 2 --intervals 0.5 --stacks 1"
                                   " --accum-grid 2 --timing-sizes 48x28 --methods none,dis"
                                   " --keyboard " + (test::shared_data_dir() / "focalstack-keyboard").string() +
                                   " --report " + (dir / "report2").string()),
                              log),
            0)
      << log;
  EXPECT_TRUE(fs::exists(dir / "report2/fig8_timing.png"));
}

TEST(MotionCli, BenchMotionReportsStagesPerStack) {
  const fs::path json = test::temp_dir() / "b.json";
  std::string log;
  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " +
                    mrfs("bench motion --size 48x28 --focal-images 2,3 --json " + json.string()),
                log),
            0)
      << log;
  const auto doc = nlohmann::json::parse(core::read_text_file(json).value());
  ASSERT_EQ(doc["stacks"].size(), 2u);
  EXPECT_EQ(doc["stacks"][1]["focal_images"], 3);
  for (const char* k : {"flow_ms", "concat_ms", "remap_ms", "total_ms"})
    EXPECT_TRUE(doc["stacks"][1][k].is_number()) << k;
  EXPECT_GT(doc["stacks"][1]["flows"].get<int>(), doc["stacks"][0]["flows"].get<int>());
  EXPECT_EQ(doc["patchmatch_options"]["patch_size"], 13);
  // One flow level by level, finest first: the image's size; its passes are the start, the
  // refinement steps and the subpixel step; every level's GPU time is measured.
  const auto& levels = doc["flow_levels"];
  ASSERT_GE(levels.size(), 1u);
  EXPECT_EQ(levels[0]["width"], 48);
  EXPECT_EQ(levels[0]["height"], 28);
  const int refine = doc["patchmatch_options"]["refine_steps"].get<int>();
  if (levels.size() > 1) {
    EXPECT_EQ(levels[0]["passes"].get<int>(), 1 + refine + 1);
  }
  for (const auto& l : levels) EXPECT_GT(l["gpu_ms"].get<double>(), 0.0) << l;
}

TEST(MotionCli, BenchMotionTakesThePaperSingleLevelSetting) {
  const fs::path json = test::temp_dir() / "b.json";
  std::string log;
  ASSERT_EQ(test::run_command(mrfs("bench motion --size 48x28 --focal-images 2 --patch-size 9 "
                                   "--pyramid-levels 1 --json " +
                                   json.string()),
                              log),
            0)
      << log;
  const auto doc = nlohmann::json::parse(core::read_text_file(json).value());
  EXPECT_EQ(doc["patchmatch_options"]["patch_size"], 9);
  EXPECT_EQ(doc["patchmatch_options"]["max_levels"], 1);
  EXPECT_NE(test::run_command(mrfs("bench motion --size 48x28 --patch-size 8"), log), 0);
  EXPECT_NE(log.find("patch_size must be odd"), std::string::npos) << log;
}

TEST(MotionCli, BenchMotionTakesASparsePatchAndFewerRefinementSteps) {
  const fs::path json = test::temp_dir() / "b.json";
  std::string log;
  ASSERT_EQ(test::run_command(mrfs("bench motion --size 160x90 --focal-images 2 --patch-stride 3 "
                                   "--sparse-min-width 100 --refine-steps 2 --json " +
                                   json.string()),
                              log),
            0)
      << log;
  const auto doc = nlohmann::json::parse(core::read_text_file(json).value());
  EXPECT_EQ(doc["patchmatch_options"]["patch_stride"], 3);
  EXPECT_EQ(doc["patchmatch_options"]["sparse_min_width"], 100);
  EXPECT_EQ(doc["patchmatch_options"]["refine_steps"], 2);
  ASSERT_GE(doc["flow_levels"].size(), 2u);
  EXPECT_EQ(doc["flow_levels"][0]["passes"], 1 + 2 + 1);
  EXPECT_NE(test::run_command(mrfs("bench motion --size 48x28 --patch-stride 17"), log), 0);
  EXPECT_NE(log.find("patch_stride must be"), std::string::npos) << log;
}

}  // namespace
}  // namespace mrfs
