// The mrfs command line end to end: capture import, scene import, play.
#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <stb_image.h>

#include "engine/core/file_io.h"
#include "engine/image/exr_io.h"
#include "engine/image/png_io.h"
#include "engine/scene/scene_file.h"
#include "tests/pipeline/demo_fixture.h"
#include "tests/support/test_support.h"

namespace mrfs {
namespace {
namespace fs = std::filesystem;

std::string mrfs(const std::string& args) {
  return test::binary_path().string() + " " + args;
}

// Copies content/demo and content/eval (and the assets they use) into <dir>, beside the
// capture imported there.
void copy_content_scenes(const fs::path& dir) { test::copy_content(dir, {"demo", "eval"}); }

// Imports the shared keyboard sweep into <dir>/content/captures/keyboard, where the content
// scenes (copied into <dir>/content) look for it.
void import_keyboard_capture(const fs::path& dir) {
  std::string out;
  ASSERT_EQ(
      test::run_command(
          mrfs("capture import " + (test::shared_data_dir() / "focalstack-keyboard").string() +
               " --focus-range 4:0.5 --out " + (dir / "content/captures/keyboard").string()),
          out),
      0)
      << out;
}

TEST(Cli, PlayWritesEyeImagesOverTheCapture) {
  const auto dir = test::temp_dir();
  std::string out;
  // The demo scene, pointed at a capture imported here (its own lives in content/captures).
  import_keyboard_capture(dir);
  if (HasFatalFailure()) return;
  test::copy_content(dir, {"demo"});
  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " + mrfs("play " + (dir / "content/demo/desk.mrscene").string() +
                                            " --out " + (dir / "out").string() + " --size 128x76"),
                out),
            0)
      << out;
  EXPECT_NE(out.find("wrote"), std::string::npos);
  EXPECT_NE(out.find("capture stack: wrote"), std::string::npos) << out;
  for (const char* eye : {"left", "right"}) {
    for (const char* suffix : {".png", ".exr", "_render.png", "_alpha.png", "_depth.png"})
      EXPECT_TRUE(fs::exists(dir / "out" / (std::string(eye) + suffix))) << eye << suffix;
    auto exr = image::read_exr(dir / "out" / (std::string(eye) + ".exr"));
    ASSERT_TRUE(exr) << exr.error().message;
    EXPECT_EQ(exr.value().channel_names,
              (std::vector<std::string>{"R", "G", "B", "Z", "render.A", "render.B", "render.G",
                                        "render.R"}));
    EXPECT_EQ(exr.value().image.width, 128);
    // _render.png has straight alpha (the EXR's render layer is premultiplied) and _depth.png
    // holds millimetres in 16 bits (the EXR's Z is metres), as the README says.
    const image::Image& e = exr.value().image;  // R G B Z render.A render.B render.G render.R
    auto render = image::read_png(dir / "out" / (std::string(eye) + "_render.png"), image::PngEncoding::srgb);
    ASSERT_TRUE(render) << render.error().message;
    int w16 = 0, h16 = 0, c16 = 0;
    uint16_t* depth16 = stbi_load_16((dir / "out" / (std::string(eye) + "_depth.png")).c_str(), &w16, &h16, &c16, 1);
    ASSERT_NE(depth16, nullptr) << "_depth.png is not a 16-bit PNG";
    ASSERT_EQ(w16, 128);
    int see_through = 0, opaque = 0;
    for (int y = 0; y < e.height; ++y)
      for (int x = 0; x < e.width; ++x) {
        const float a = e.at(x, y, 4);
        EXPECT_NEAR(render.value().at(x, y, 3), a, 1.0 / 255 + 1e-4);
        if (a > 0.2f && a < 0.8f) {  // straight colour = premultiplied / alpha
          ++see_through;
          EXPECT_NEAR(render.value().at(x, y, 0), e.at(x, y, 7) / a, 0.03) << x << "," << y;
        }
        if (a == 1.0f && std::isfinite(e.at(x, y, 3))) {
          ++opaque;
          EXPECT_NEAR(depth16[size_t(y) * 128 + x], e.at(x, y, 3) * 1000.0f, 1.0) << x << "," << y;
        }
      }
    stbi_image_free(depth16);
    EXPECT_GT(see_through, 20) << "the tinted glass is half transparent";
    EXPECT_GT(opaque, 200);
    // Where nothing virtual is drawn the composite is the capture itself: not black.
    auto png = image::read_png(dir / "out" / (std::string(eye) + ".png"), image::PngEncoding::raw);
    ASSERT_TRUE(png);
    EXPECT_GT(png.value().at(2, 2, 0) + png.value().at(2, 2, 1) + png.value().at(2, 2, 2), 0.05f);
    // The rendered focal stack: one image per capture frame, at its focus distance.
    auto stack = image::read_exr_stack(dir / "out" / (std::string(eye) + "_stack.exr"));
    ASSERT_TRUE(stack) << stack.error().message;
    ASSERT_EQ(stack.value().size(), 15u);
    EXPECT_NEAR(stack.value().focus_D.front(), 4.0, 1e-6);
    EXPECT_NEAR(stack.value().focus_D.back(), 0.5, 1e-6);
    EXPECT_EQ(stack.value().images[0].width, 128);
    EXPECT_EQ(stack.value().images[0].channels, 4);
    auto sheet =
        image::read_png(dir / "out" / (std::string(eye) + "_stack.png"), image::PngEncoding::raw);
    ASSERT_TRUE(sheet) << sheet.error().message;
    EXPECT_EQ(sheet.value().width, 4 * 32);
    // The MR stack on the scene's layered display (2 panels over 0.6 D around 1.5 D).
    auto panels = image::read_exr_stack(dir / "out" / (std::string(eye) + "_panels.exr"));
    ASSERT_TRUE(panels) << panels.error().message;
    ASSERT_EQ(panels.value().size(), 2u);
    EXPECT_NEAR(panels.value().focus_D[0], 1.8, 1e-6);
    EXPECT_NEAR(panels.value().focus_D[1], 1.2, 1e-6);
    EXPECT_EQ(panels.value().images[0].width, 128);
    for (const auto& p : panels.value().images)
      for (float v : p.pixels) ASSERT_TRUE(v >= 0.0f && v <= 1.0f);
    auto perceived = image::read_png(dir / "out" / (std::string(eye) + "_perceived.png"),
                                     image::PngEncoding::raw);
    ASSERT_TRUE(perceived) << perceived.error().message;
    EXPECT_EQ(perceived.value().width, 3 * 128 + 2 * 4);
  }
  auto summary = core::read_text_file(dir / "out/play.json");
  ASSERT_TRUE(summary) << summary.error().message;
  const auto doc = nlohmann::json::parse(summary.value());
  EXPECT_EQ(doc["eyes"][0]["display"]["layout"], "2L-0.6D");
  EXPECT_EQ(doc["eyes"][0]["display"]["focus_D"].size(), 7u);
  // The demo's phantom hand occludes: paper mixing from phantom depth, its depth map written.
  EXPECT_EQ(doc["eyes"][0]["mix"]["mode"], "paper");
  EXPECT_EQ(doc["eyes"][0]["mix"]["real_depth_source"], "phantom");
  EXPECT_GT(double(doc["eyes"][0]["mix"]["mix_gpu_ms"]), 0.0);
  EXPECT_EQ(doc["eyes"][0]["display"]["mix"]["mode"], "paper");
  auto real_depth = image::read_exr(dir / "out/left_real_depth.exr");
  ASSERT_TRUE(real_depth) << real_depth.error().message;
  EXPECT_EQ(real_depth.value().channel_names, (std::vector<std::string>{"D", "Z"}));
  float nearest_D = 0;
  for (int y = 0; y < real_depth.value().image.height; ++y)
    for (int x = 0; x < real_depth.value().image.width; ++x)
      nearest_D = std::max(nearest_D, real_depth.value().image.at(x, y, 0));
  EXPECT_NEAR(nearest_D, 1.0 / 0.28, 0.6);  // the hand, about 0.28 m away
  EXPECT_TRUE(fs::exists(dir / "out/left_real_depth.png"));
  // The capture's stack: its one sweep, a still stack, shown as captured unless asked.
  EXPECT_EQ(doc["capture_stack"]["frames"], nlohmann::json::array({0, 14}));
  EXPECT_EQ(doc["capture_stack"]["motion"], "none");
  auto capture_stack = image::read_exr_stack(dir / "out/capture_stack.exr");
  ASSERT_TRUE(capture_stack) << capture_stack.error().message;
  EXPECT_EQ(capture_stack.value().size(), 15u);
}

TEST(Cli, SceneImportCreatesAndExtendsAScene) {
  const auto dir = test::temp_dir();
  std::string out;
  const fs::path scene = dir / "s.mrscene";
  for (const char* model :
       {"gltf/tinygltf-models/box01.glb", "gltf/tinygltf-models/Cube/Cube.gltf"})
    ASSERT_EQ(test::run_command(mrfs("scene import " + (test::shared_data_dir() / model).string() +
                                     " --into " + scene.string()),
                                out),
              0)
        << out;
  auto s = scene::load_scene(scene);
  ASSERT_TRUE(s) << s.error().message;
  int meshes = 0;
  s.value().registry.view<scene::Mesh>().each([&](core::Entity, scene::Mesh& m) {
    ++meshes;
    EXPECT_TRUE(fs::exists(s.value().resolve(m.asset)))
        << m.asset << " resolves from the scene folder";
  });
  EXPECT_EQ(meshes, 2);
}

TEST(Cli, PlayWithoutABackgroundAndBenchRaster) {
  const auto dir = test::temp_dir();
  const fs::path scene = dir / "s.mrscene";
  std::ofstream(scene) << R"({"format": "mrscene", "version": 1, "entities": [
      {"id": 0, "components": {"RigCamera": {"eye": "left"}}},
      {"id": 1, "components": {"Transform": {"translation": [0, 0, -2]},
                               "Mesh": {"asset": "builtin:sphere"}, "VirtualContent": {}}}]})";
  std::string out;
  ASSERT_EQ(test::run_command("MRFS_VALIDATION=1 " + mrfs("play " + scene.string() + " --out " +
                                                          (dir / "out").string() + " --size 64x40"),
                              out),
            0)
      << out;
  EXPECT_TRUE(fs::exists(dir / "out/left_render.png"));
  EXPECT_TRUE(fs::exists(dir / "out/left.exr"));
  EXPECT_FALSE(fs::exists(dir / "out/left.png")) << "no composite without a capture";
  EXPECT_FALSE(fs::exists(dir / "out/right.exr")) << "the scene has no right camera";
  ASSERT_EQ(
      test::run_command(mrfs("bench raster " + scene.string() + " --frames 3 --size 64x40 --json " +
                             (dir / "bench.json").string()),
                        out),
      0)
      << out;
  auto text = core::read_text_file(dir / "bench.json");
  ASSERT_TRUE(text);
  const auto doc = nlohmann::json::parse(text.value());
  EXPECT_EQ(doc["raster_gpu_ms"].size(), 3u);
  EXPECT_GT(doc["raster_gpu_ms_median"].get<double>(), 0.0);
}

TEST(Cli, EvalRenderWritesTheTableJsonAndReport) {
  const auto dir = test::temp_dir();
  std::string out;
  import_keyboard_capture(dir);
  if (HasFatalFailure()) return;
  copy_content_scenes(dir);
  const fs::path json = dir / "eval.json", report = dir / "report";
  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " +
                    mrfs("eval render " + (dir / "content/eval/scene_b_perforated.mrscene").string() +
                         " --size 128x76 --focal-images 3 --accum-grid 5 --timing-runs 2 --json " +
                         json.string() + " --report " + report.string()),
                out),
            0)
      << out;
  auto text = core::read_text_file(json);
  ASSERT_TRUE(text) << text.error().message;
  const auto doc = nlohmann::json::parse(text.value());
  ASSERT_EQ(doc["scenes"].size(), 1u);
  EXPECT_EQ(doc["scenes"][0]["name"], "scene_b_perforated");
  EXPECT_EQ(doc["focus_D"].size(), 3u);
  EXPECT_EQ(int(doc["timing_runs"]), 2);
  const auto& methods = doc["scenes"][0]["methods"];
  for (const char* m : {"ddc", "five", "stereo"}) {
    ASSERT_TRUE(methods.contains(m)) << m;
    EXPECT_GT(double(methods[m]["psnr"]), 20.0) << m;
    EXPECT_GT(double(methods[m]["ssim"]), 0.5) << m;
    EXPECT_LE(double(methods[m]["ssim"]), 1.0) << m;
    EXPECT_GT(double(methods[m]["ms_views"]), 0.0) << m;
  }
  EXPECT_GT(double(methods["ddc"]["ms_filter"]), 0.0);
  for (const char* m : {"five", "stereo"}) {
    EXPECT_GT(double(methods[m]["ms_naive"]), 0.0) << m;
    EXPECT_GT(double(methods[m]["ms_sorted"]), 0.0) << m;
    EXPECT_GT(double(methods[m]["ms_spans"]), 0.0) << m;
    // The spans filter has the sorted one's weights: the same quality, to rounding.
    EXPECT_NEAR(double(methods[m]["psnr_spans"]), double(methods[m]["psnr"]), 0.1) << m;
    EXPECT_NEAR(double(methods[m]["ssim_spans"]), double(methods[m]["ssim"]), 0.002) << m;
  }
  EXPECT_EQ(int(methods["five"]["views"]), 5);
  EXPECT_EQ(int(methods["stereo"]["views"]), 2);
  // report.md holds Table 1 with the JSON's numbers.
  auto md = core::read_text_file(report / "report.md");
  ASSERT_TRUE(md) << md.error().message;
  char psnr_row[160];
  std::snprintf(psnr_row, sizeof psnr_row, "| scene_b_perforated | PSNR dB | %.2f | %.2f | %.2f |",
                double(methods["ddc"]["psnr"]), double(methods["five"]["psnr"]),
                double(methods["stereo"]["psnr"]));
  EXPECT_NE(md.value().find(psnr_row), std::string::npos) << psnr_row << "\n" << md.value();
  auto crops = image::read_png(report / "scene_b_perforated_crops.png", image::PngEncoding::raw);
  ASSERT_TRUE(crops) << crops.error().message;
  EXPECT_GT(crops.value().width, 3 * 51);  // three crops of 2/5 of 128 px side by side

  // Without its capture the scene cannot be judged: a clear error, not a silent result.
  fs::remove_all(dir / "content/captures");
  EXPECT_NE(
      test::run_command(mrfs("eval render " + (dir / "content/eval/scene_b_perforated.mrscene").string() +
                             " --size 64x40 --accum-grid 3"),
                        out),
      0);
  EXPECT_NE(out.find("CaptureBackground.capture"), std::string::npos) << out;
}

// Edits the RealDepth of the demo scene copied into <dir>/demo.
void set_demo_real_depth(const fs::path& dir, const std::string& source, bool drop_phantoms) {
  auto text = core::read_text_file(dir / "content/demo/desk.mrscene");
  ASSERT_TRUE(text);
  auto doc = nlohmann::json::parse(text.value());
  for (auto& e : doc["entities"]) {
    auto& c = e["components"];
    if (c.contains("CaptureBackground"))
      c["RealDepth"] = {{"source", source}, {"mix", "paper"}, {"min_confidence", 0.2}};
    if (drop_phantoms && c.contains("PhantomOccluder")) c.erase("PhantomOccluder");
  }
  ASSERT_TRUE(core::write_text_file_atomically(dir / "content/demo/desk.mrscene", doc.dump(2)));
}

TEST(Cli, PlayMixesWithDepthFromFocusAndNamesASourceTheSceneLacks) {
  const auto dir = test::temp_dir();
  std::string out;
  import_keyboard_capture(dir);
  if (HasFatalFailure()) return;
  copy_content_scenes(dir);
  set_demo_real_depth(dir, "focus", true);
  const std::string play =
      mrfs("play " + (dir / "content/demo/desk.mrscene").string() + " --out " + (dir / "out").string() +
           " --size 128x76");
  ASSERT_EQ(test::run_command("MRFS_VALIDATION=1 " + play, out), 0) << out;
  auto doc = nlohmann::json::parse(core::read_text_file(dir / "out/play.json").value());
  EXPECT_EQ(doc["eyes"][0]["mix"]["real_depth_source"], "focus");
  const double confident = doc["eyes"][0]["mix"]["confident_fraction"];
  EXPECT_GT(confident, 0.1);
  EXPECT_LE(confident, 1.0);
  auto depth = image::read_exr(dir / "out/left_real_depth.exr");
  ASSERT_TRUE(depth);
  EXPECT_EQ(depth.value().channel_names, (std::vector<std::string>{"D", "Z", "confidence"}));
  // The keyboard sweep spans 4-0.5 D: every estimate lies in it (or is far, 0 D, if unknown).
  for (int y = 0; y < 76; ++y)
    for (int x = 0; x < 128; ++x) {
      const float D = depth.value().image.at(x, y, 0);
      ASSERT_TRUE(D == 0.0f || (D >= 0.5f - 1e-4f && D <= 4.0f + 1e-4f)) << D;
    }
  // A phantom source without phantom geometry, a capture source without a depth channel.
  set_demo_real_depth(dir, "phantom", true);
  EXPECT_NE(test::run_command(play, out), 0);
  EXPECT_NE(out.find("RealDepth.source phantom: the scene has no enabled PhantomOccluder"),
            std::string::npos)
      << out;
  set_demo_real_depth(dir, "capture", false);
  EXPECT_NE(test::run_command(play, out), 0);
  EXPECT_NE(out.find("RealDepth.source capture: the capture has no depth channel"),
            std::string::npos)
      << out;
}

TEST(Cli, EvalMixJudgesEveryMethodAndBenchMixTimesThePasses) {
  const auto dir = test::temp_dir();
  std::string out;
  copy_content_scenes(dir);
  const fs::path json = dir / "mix.json", report = dir / "report";
  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " +
                    mrfs("eval mix " + (dir / "content/eval/mix_a_post.mrscene").string() +
                         " --size 128x76 --focal-images 3 --accum-grid 5 --json " + json.string() +
                         " --report " + report.string()),
                out),
            0)
      << out;
  const auto doc = nlohmann::json::parse(core::read_text_file(json).value());
  ASSERT_EQ(doc["scenes"].size(), 1u);
  const auto& scene = doc["scenes"][0];
  EXPECT_EQ(scene["name"], "mix_a_post");
  EXPECT_GT(double(scene["region_fraction"]), 0.0);
  for (const char* m : {"over", "phantom", "paper", "paper_capture_depth", "focus"}) {
    ASSERT_TRUE(scene["methods"].contains(m)) << m;
    EXPECT_EQ(scene["methods"][m]["per_focus"].size(), 3u) << m;
    EXPECT_GT(double(scene["methods"][m]["ssim_region"]), 0.0) << m;
  }
  // The post stands in front of virtual objects: painting them over it ("over") is far worse
  // than letting it occlude them.
  EXPECT_GT(double(scene["methods"]["paper"]["psnr_region"]),
            double(scene["methods"]["over"]["psnr_region"]) + 3.0);
  EXPECT_TRUE(scene["methods"]["focus"].contains("depth_error_D"));
  EXPECT_TRUE(fs::exists(report / "report.md"));
  EXPECT_TRUE(fs::exists(report / "mix_a_post_crops.png"));

  const fs::path bench = dir / "bench.json";
  ASSERT_EQ(test::run_command("MRFS_VALIDATION=1 " +
                                  mrfs("bench mix " + (dir / "content/eval/mix_a_post.mrscene").string() +
                                       " --size 128x76 --runs 1 --json " + bench.string()),
                              out),
            0)
      << out;
  const auto b = nlohmann::json::parse(core::read_text_file(bench).value());
  for (const char* k : {"ms_depth_from_focus", "ms_mix", "ms_sorted_filter"})
    EXPECT_GT(double(b[k]), 0.0) << k;
  EXPECT_FALSE(std::string(b["device"]).empty());
}

TEST(Cli, BenchRenderReportsEveryMethodWithPeakMemory) {
  const auto dir = test::temp_dir();
  std::string out;
  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " +
                    mrfs("bench render " +
                         (test::source_dir() / "content/eval/scene_a_slats.mrscene").string() +
                         " --frames 2 --size 64x40 --focal-images 3 --json " +
                         (dir / "bench.json").string()),
                out),
            0)
      << out;
  auto text = core::read_text_file(dir / "bench.json");
  ASSERT_TRUE(text) << text.error().message;
  const auto doc = nlohmann::json::parse(text.value());
  ASSERT_EQ(doc["methods"].size(), 7u);
  for (const auto& m : doc["methods"]) {
    EXPECT_GT(double(m["ms_stack"]), 0.0) << m["name"];
    EXPECT_GT(double(m["peak_gpu_mib"]), 0.0) << m["name"];
    // Each frame's time, of which the median (of two: the slower) is the one reported.
    const auto& frames = m["per_frame"]["ms_stack"];
    ASSERT_EQ(frames.size(), 2u) << m["name"];
    EXPECT_DOUBLE_EQ(double(m["ms_stack"]), std::max(double(frames[0]), double(frames[1])));
    EXPECT_EQ(m["per_frame"]["ms_filter"].size(), 2u) << m["name"];
  }
  EXPECT_EQ(doc["methods"][1]["name"], "five_sorted");
  EXPECT_EQ(doc["methods"][3]["name"], "five_spans");
  EXPECT_EQ(doc["methods"][6]["name"], "stereo_spans");
  EXPECT_GT(double(doc["methods"][1]["ms_mpi"]), 0.0);
}

TEST(Cli, BenchRenderTimesOnlyTheMethodsAskedFor) {
  const auto dir = test::temp_dir();
  const std::string scene =
      (test::source_dir() / "content/eval/scene_a_slats.mrscene").string() +
      " --frames 1 --size 64x40 --focal-images 3 --json " + (dir / "bench.json").string();
  std::string out;
  ASSERT_EQ(test::run_command(mrfs("bench render " + scene + " --methods five_spans,ddc"), out), 0)
      << out;
  const auto doc = nlohmann::json::parse(core::read_text_file(dir / "bench.json").value());
  ASSERT_EQ(doc["methods"].size(), 2u);
  EXPECT_EQ(doc["methods"][0]["name"], "ddc");
  EXPECT_EQ(doc["methods"][1]["name"], "five_spans");
  EXPECT_NE(test::run_command(mrfs("bench render " + scene + " --methods five_spanz"), out), 0);
  EXPECT_NE(out.find("no method 'five_spanz'"), std::string::npos) << out;
}

TEST(Cli, DisplayFollowsAGazeTraceAndWritesPanelsPerFrame) {
  const auto dir = test::temp_dir();
  std::string out;
  import_keyboard_capture(dir);
  if (HasFatalFailure()) return;
  // Vergence 2 D, then the tracker loses the eyes (held, then the default), then 3 D.
  std::ofstream(dir / "gaze.csv") << "t_s,vergence_D\n0,2.0\n0.05,2.0\n0.06,nan\n1.0,3.0\n";
  std::ofstream(dir / "layout.json")
      << R"({"panels": 3, "volume_D": 1.2, "processing_width_px": 96, "processing_height_px": 64,
            "iterations": 2})";
  const fs::path shown = dir / "shown";
  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " + mrfs("display " + (dir / "content/captures/keyboard").string() +
                                            " --gaze " + (dir / "gaze.csv").string() +
                                            " --layout " + (dir / "layout.json").string() +
                                            " --fps 5 --out " + shown.string() + " --perceive 1.5"),
                out),
            0)
      << out;
  auto text = core::read_text_file(shown / "display.json");
  ASSERT_TRUE(text) << text.error().message;
  const auto doc = nlohmann::json::parse(text.value());
  const auto& frames = doc["frames"];
  ASSERT_EQ(frames.size(), 6u);  // 1 s of trace at 5 fps, both ends included
  EXPECT_EQ(frames[0]["gaze_state"], "tracking");
  EXPECT_DOUBLE_EQ(double(frames[0]["center_D"]), 2.0);
  EXPECT_EQ(frames[2]["gaze_state"], "holding");  // 0.4 s: last valid sample 0.35 s old
  EXPECT_DOUBLE_EQ(double(frames[2]["center_D"]), 2.0);
  EXPECT_EQ(frames[4]["gaze_state"], "fallback");
  EXPECT_EQ(frames[5]["gaze_state"], "tracking");
  EXPECT_DOUBLE_EQ(double(frames[5]["center_D"]), 3.0);
  for (const char* f :
       {"frame_000005_panel0.png", "frame_000005_panel2.png", "frame_000005_panels.exr",
        "frame_000005_perceived_1.50D.png", "frame_000005_perceived_vergence.png", "frames.json"})
    EXPECT_TRUE(fs::exists(shown / f)) << f;
  auto panels = image::read_exr_stack(shown / "frame_000005_panels.exr");
  ASSERT_TRUE(panels) << panels.error().message;
  ASSERT_EQ(panels.value().size(), 3u);
  EXPECT_NEAR(panels.value().focus_D[0], 3.6, 1e-6);  // the near panel of the volume at 3 D
  EXPECT_EQ(panels.value().images[0].width, 96);

  // A multi-part EXR stack is input too: the panels just written (3.6 / 3.0 / 2.4 D) cover
  // the same volume again.
  ASSERT_EQ(
      test::run_command(
          "MRFS_VALIDATION=1 " + mrfs("display " + (shown / "frame_000005_panels.exr").string() +
                                      " --vergence 3.0 --layout " + (dir / "layout.json").string() +
                                      " --out " + (dir / "again").string()),
          out),
      0)
      << out;
  EXPECT_TRUE(fs::exists(dir / "again/frame_000000_panels.exr"));

  // Looking past either end of what the capture covers (4-0.5 D) never stops the display: the
  // volume stays inside, and the frames say so.
  std::ofstream(dir / "past.csv") << "t_s,vergence_D\n0,6.0\n0.2,6.0\n0.4,0.1\n0.6,0.1\n0.8,2.0\n";
  ASSERT_EQ(test::run_command(mrfs("display " + (dir / "content/captures/keyboard").string() + " --gaze " +
                                   (dir / "past.csv").string() + " --layout " +
                                   (dir / "layout.json").string() + " --fps 5 --out " +
                                   (dir / "x").string()),
                              out),
            0)
      << out;
  auto past = core::read_text_file(dir / "x/display.json");
  ASSERT_TRUE(past);
  const auto past_doc = nlohmann::json::parse(past.value());
  const auto& past_frames = past_doc["frames"];
  ASSERT_EQ(past_frames.size(), 5u);
  EXPECT_TRUE(past_frames[0]["volume_clamped"].get<bool>());  // 6 D: nearer than 4 D
  EXPECT_NEAR(double(past_frames[0]["center_D"]), 4.0 - 0.6, 1e-6);  // volume 1.2 D
  EXPECT_TRUE(past_frames[2]["volume_clamped"].get<bool>());  // 0.1 D: farther than 0.5 D
  EXPECT_NEAR(double(past_frames[2]["center_D"]), 0.5 + 0.6, 1e-6);
  EXPECT_FALSE(past_frames[4]["volume_clamped"].get<bool>());  // 2 D: inside
  EXPECT_EQ(past_doc["volume_clamped_frames"], 4);
  std::ofstream(dir / "bad.csv") << "t_s,vergence_D\n0,2\n0.5,2\n0.2,2\n";
  EXPECT_NE(test::run_command(mrfs("display " + (dir / "content/captures/keyboard").string() + " --gaze " +
                                   (dir / "bad.csv").string() + " --out " + (dir / "y").string()),
                              out),
            0);
  EXPECT_NE(out.find("bad.csv:4: time 0.2"), std::string::npos) << out;
}

TEST(Cli, EvalDecomposeAndEvalDisplayWriteTheirJsonAndPlots) {
  const auto dir = test::temp_dir();
  std::string out;
  import_keyboard_capture(dir);
  if (HasFatalFailure()) return;
  copy_content_scenes(dir);
  const fs::path scene = dir / "content/eval/scene_a_slats.mrscene";
  ASSERT_EQ(
      test::run_command("MRFS_VALIDATION=1 " +
                            mrfs("eval decompose " + scene.string() +
                                 " --size 96x64 --iterations 3 --timing-runs 1 --json " +
                                 (dir / "d.json").string() + " --report " + (dir / "d").string()),
                        out),
      0)
      << out;
  auto text = core::read_text_file(dir / "d.json");
  ASSERT_TRUE(text) << text.error().message;
  auto doc = nlohmann::json::parse(text.value());
  for (const char* m : {"sart", "weighted", "weighted_then_plain"}) {
    ASSERT_EQ(doc["convergence"][m]["psnr"].size(), 3u) << m;
    EXPECT_GT(double(doc["convergence"][m]["psnr"][2]), 20.0) << m;
    EXPECT_GT(double(doc["convergence"][m]["ssim"][2]), 0.95) << m;  // the perceived image is close
  }
  EXPECT_GT(double(doc["convergence"]["fourier"]["ms"]), 0.0);
  ASSERT_EQ(doc["timing"].size(), 3u);
  EXPECT_EQ(doc["timing"][2]["layout"], "3L-1.2D");
  EXPECT_EQ(int(doc["timing"][2]["focal_images"]), 13);
  EXPECT_GT(double(doc["timing"][0]["weighted"]["iteration_ms"]), 0.0);
  EXPECT_TRUE(fs::exists(dir / "d/report.md"));
  EXPECT_TRUE(fs::exists(dir / "d/fig10_convergence.png"));

  ASSERT_EQ(test::run_command(
                "MRFS_VALIDATION=1 " + mrfs("bench decompose " + scene.string() +
                                            " --size 64x38 --iterations 2 --runs 1 --json " +
                                            (dir / "b.json").string()),
                out),
            0)
      << out;
  text = core::read_text_file(dir / "b.json");
  ASSERT_TRUE(text) << text.error().message;
  doc = nlohmann::json::parse(text.value());
  EXPECT_EQ(doc["bench"], "decompose");
  ASSERT_EQ(doc["layouts"].size(), 3u);
  EXPECT_EQ(doc["layouts"][1]["layout"], "3L-0.6D");
  for (const char* m : {"sart", "weighted"})
    EXPECT_GT(double(doc["layouts"][1][m]["iteration_ms"]), 0.0) << m;
  EXPECT_GT(double(doc["layouts"][1]["fourier"]["ms"]), 0.0);

  ASSERT_EQ(
      test::run_command(
          "MRFS_VALIDATION=1 " +
              mrfs("eval display " + scene.string() +
                   " --size 96x64 --max-cpd 3 --offset-step 0.3 --grating-iterations 4 --json " +
                   (dir / "v.json").string() + " --report " + (dir / "v").string()),
          out),
      0)
      << out;
  text = core::read_text_file(dir / "v.json");
  ASSERT_TRUE(text) << text.error().message;
  doc = nlohmann::json::parse(text.value());
  const auto& layouts = doc["contrast"]["layouts"];
  ASSERT_EQ(doc["contrast"]["offsets_D"].size(), 5u);
  for (const char* l : {"varifocal", "2L-0.6D", "3L-0.6D", "3L-1.2D"}) {
    ASSERT_TRUE(layouts.contains(l)) << l;
    ASSERT_EQ(layouts[l]["contrast"].size(), 5u) << l;
    ASSERT_EQ(layouts[l]["contrast"][0].size(), 3u) << l;
  }
  // The varifocal display is sharp when the tracker is right and loses contrast when it errs.
  EXPECT_GT(double(layouts["varifocal"]["mean_contrast"][2]), 0.9);
  EXPECT_LT(double(layouts["varifocal"]["mean_contrast"][4]),
            double(layouts["varifocal"]["mean_contrast"][2]) - 0.1);
  ASSERT_EQ(doc["quality"].size(), 1u);
  EXPECT_EQ(doc["quality"][0]["layouts"]["2L-0.6D"]["psnr"].size(), 6u);
  EXPECT_TRUE(fs::exists(dir / "v/fig11_contrast.png"));
  EXPECT_TRUE(fs::exists(dir / "v/fig11_quality.png"));
}

TEST(Cli, BadInputGivesAClearErrorAndNonZeroStatus) {
  const auto dir = test::temp_dir();
  std::string out;
  EXPECT_NE(test::run_command(
                mrfs("play " + (dir / "none.mrscene").string() + " --out " + dir.string()), out),
            0);
  EXPECT_NE(out.find("none.mrscene"), std::string::npos) << out;
  EXPECT_NE(
      test::run_command(mrfs("capture import " + dir.string() + " --focus-range 4 --out x"), out),
      0);
  EXPECT_NE(out.find("--focus-range"), std::string::npos) << out;
  EXPECT_NE(test::run_command(mrfs("capture import " + dir.string() +
                                   " --focus-range 4:0.5 --out x --order shuffled"),
                              out),
            0);
  EXPECT_NE(out.find("--order: 'shuffled'"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(mrfs("frobnicate"), out), 2);  // usage errors exit with 2
  EXPECT_NE(out.find("'frobnicate' is not a command"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(mrfs("--version"), out), 0) << out;
  EXPECT_EQ(out.rfind("mrfs 0.", 0), 0u) << out;
}

// Every verb `mrfs --help` lists has its own --help naming each of its options; an option a
// verb does not know is a usage error (exit 2) that names it, and a misspelling gets the
// closest valid option, before any work is done.
TEST(Cli, EveryVerbHasHelpAndUnknownOptionsAreUsageErrors) {
  std::string usage;
  ASSERT_EQ(test::run_command(mrfs("--help"), usage), 0) << usage;
  std::istringstream lines(usage);
  std::vector<std::pair<std::string, std::vector<std::string>>> verbs;  // verb, its options
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("  mrfs ", 0) == 0) {
      std::istringstream words(line.substr(7));
      std::string verb, word;
      while (words >> word && word[0] != '<' && word[0] != '[') verb += (verb.empty() ? "" : " ") + word;
      verbs.push_back({verb, {}});
    }
    if (verbs.empty()) continue;
    for (size_t at = line.find("[--"); at != std::string::npos; at = line.find("[--", at + 1))
      verbs.back().second.push_back(line.substr(at + 1, line.find_first_of(" ]", at + 1) - at - 1));
  }
  ASSERT_GE(verbs.size(), 20u) << usage;
  for (const auto& [verb, options] : verbs) {
    std::string out;
    ASSERT_EQ(test::run_command(mrfs(verb + " --help"), out), 0) << verb << "\n" << out;
    EXPECT_NE(out.find("Options:"), std::string::npos) << verb;
    for (const std::string& o : options) EXPECT_NE(out.find(o), std::string::npos) << verb << " " << o;
    EXPECT_EQ(test::run_command(mrfs(verb + " --definitely-not-an-option 1"), out), 2) << verb << out;
    EXPECT_NE(out.find("'--definitely-not-an-option' is not an option of mrfs " + verb),
              std::string::npos) << out;
  }
  // A slip of the keyboard: the job does not run, and the message says what was meant.
  const auto dir = test::temp_dir();
  std::string out;
  EXPECT_EQ(test::run_command(mrfs("play " + (test::source_dir() / "content/demo/desk.mrscene").string() +
                                   " --out " + (dir / "p").string() + " --motoin dis"),
                              out),
            2);
  EXPECT_NE(out.find("did you mean --motion?"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "p"));
  EXPECT_EQ(test::run_command(mrfs("play --out"), out), 2);  // a missing value
  EXPECT_NE(out.find("--out"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(mrfs("bench capture stray"), out), 2);  // takes no positionals
  EXPECT_NE(out.find("'stray'"), std::string::npos) << out;
  // A negative number is a value, not an option: it reaches the verb, which judges it.
  EXPECT_EQ(test::run_command(mrfs("play x.mrscene --out " + (dir / "q").string() + " --frame -1"), out), 1);
  EXPECT_NE(out.find("--frame: expected a frame index"), std::string::npos) << out;
}

}  // namespace
}  // namespace mrfs
