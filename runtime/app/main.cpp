// mrfs: the command line. cli.cpp declares and parses each verb's arguments; the handlers
// here check their values and call into the modules.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/core/memory.h"
#include "engine/render/renderer.h"
#include "engine/scene/gltf_loader.h"
#include "engine/scene/scene_file.h"
#include "runtime/app/args.h"
#include "runtime/app/cli.h"
#include "runtime/eval/display_eval.h"
#include "runtime/pipeline/display_run.h"
#include "runtime/eval/mix_eval.h"
#include "runtime/eval/motion_eval.h"
#include "runtime/pipeline/play.h"
#include "runtime/eval/render_eval.h"
#include "runtime/rig/capture_folder.h"

namespace fs = std::filesystem;
using namespace mrfs;
using namespace mrfs::app;

namespace {

int cmd_play(const Args& a) {
  if (a.positional.size() != 1 || !a.options.count("--out"))
    return fail("usage: mrfs play <scene> --out <dir>");
  pipeline::PlayOptions o;
  o.scene = a.positional[0];
  o.out = a.options.at("--out");
  if (a.options.count("--frame")) {
    double f;
    if (!parse_number(a.options.at("--frame"), f) || f < 0)
      return fail("--frame: expected a frame index");
    o.frame = int(f);
  }
  if (a.options.count("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return fail("--size: expected WxH");
  if (a.has("--motion")) {
    auto m = motion::parse_flow_method(a.options.at("--motion"));
    if (!m) return fail("--motion: " + m.error().message);
    o.motion = m.value();
  }
  const auto start = std::chrono::steady_clock::now();
  auto ctx = make_context();
  if (!ctx) return fail(ctx.error().message);
  auto result = pipeline::play(*ctx.value(), o);
  if (!result) return fail(result.error().message);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const auto& eye : result.value().eyes) {
    std::printf("%s eye (%dx%d, raster %.2f ms GPU, composite %.2f ms GPU):\n",
                eye.eye == scene::Eye::left ? "left" : "right", eye.width_px, eye.height_px,
                eye.raster_gpu_ms, eye.composite_gpu_ms);
    for (const auto& f : eye.files) std::printf("  wrote %s\n", f.string().c_str());
  }
  if (!result.value().capture_stack.empty())
    std::printf("capture stack: wrote %s\n", result.value().capture_stack.string().c_str());
  std::printf("summary: %s\nplay took %.2f s on %s\n", result.value().summary.string().c_str(),
              seconds, ctx.value()->device_name().c_str());
  if (ctx.value()->validation_error_count() > 0) return fail("Vulkan validation reported errors");
  return 0;
}

int cmd_scene_import(const Args& a) {
  if (a.positional.size() != 1 || !a.options.count("--into"))
    return fail("usage: mrfs scene import <model> --into <scene.mrscene>");
  const fs::path model_path = a.positional[0];
  const fs::path scene_path = a.options.at("--into");
  auto model = scene::load_gltf(model_path);
  if (!model) return fail(model.error().message);
  scene::Scene sc;
  if (core::path_exists(scene_path)) {
    auto loaded = scene::load_scene(scene_path);
    if (!loaded) return fail(loaded.error().message);
    sc = std::move(loaded.value());
  } else {
    sc.folder = scene_path.parent_path();
  }
  const fs::path scene_folder = fs::absolute(scene_path).parent_path();
  const std::string asset = fs::relative(fs::absolute(model_path), scene_folder).generic_string();
  const std::string name =
      a.options.count("--name") ? a.options.at("--name") : model_path.stem().string();
  auto root = scene::import_gltf(sc, model.value(), asset, name);
  if (!root) return fail(root.error().message);
  if (auto s = scene::save_scene(scene_path, sc); !s) return fail(s.error().message);
  std::printf("imported %s (%zu nodes, %zu meshes) as \"%s\" into %s\n",
              model_path.string().c_str(), model.value().nodes.size(), model.value().meshes.size(),
              name.c_str(), scene_path.string().c_str());
  return 0;
}

int cmd_capture_import(const Args& a) {
  if (a.positional.size() != 1 || !a.options.count("--focus-range") || !a.options.count("--out"))
    return fail("usage: mrfs capture import <folder> --focus-range <first_D>:<last_D> --out <dir>");
  rig::ImportOptions o;
  const std::string range = a.options.at("--focus-range");
  const auto colon = range.find(':');
  if (colon == std::string::npos || !parse_number(range.substr(0, colon), o.near_D) ||
      !parse_number(range.substr(colon + 1), o.far_D))
    return fail("--focus-range: expected <first_D>:<last_D>, e.g. 4:0.5");
  if (a.options.count("--order")) {
    const std::string order = a.options.at("--order");
    if (order == "natural") o.order = rig::ImportOrder::natural;
    else if (order == "name") o.order = rig::ImportOrder::name;
    else if (order.rfind("list:", 0) == 0 && order.size() > 5) {
      o.order = rig::ImportOrder::list;
      o.list_file = order.substr(5);
    } else {
      return fail("--order: '" + order + "' is not natural, name or list:FILE");
    }
  }
  if (a.options.count("--fps") && !parse_number(a.options.at("--fps"), o.fps))
    return fail("--fps: expected a number");
  if (a.options.count("--exposure-ms") &&
      !parse_number(a.options.at("--exposure-ms"), o.exposure_ms))
    return fail("--exposure-ms: expected a number");
  auto capture = rig::import_stills(a.positional[0], a.options.at("--out"), o);
  if (!capture) return fail(capture.error().message);
  std::printf("wrote capture %s: %zu frames %dx%d, focus %.3f..%.3f D\n",
              a.options.at("--out").c_str(), capture.value().frames.size(), capture.value().width,
              capture.value().height, o.near_D, o.far_D);
  return 0;
}

int cmd_bench_raster(const Args& a) {
  if (a.positional.size() != 1) return fail("usage: mrfs bench raster <scene> [--json <file>]");
  int frames = 20, w = 1024, h = 602;
  if (a.options.count("--frames")) {
    double f;
    if (!parse_number(a.options.at("--frames"), f) || f < 1)
      return fail("--frames: expected a count");
    frames = int(f);
  }
  if (a.options.count("--size") && !parse_size(a.options.at("--size"), w, h))
    return fail("--size: expected WxH");
  auto loaded = scene::load_scene(a.positional[0]);
  if (!loaded) return fail(loaded.error().message);
  auto ctx = make_context();
  if (!ctx) return fail(ctx.error().message);
  auto renderer = render::Renderer::create(*ctx.value());
  if (!renderer) return fail(renderer.error().message);
  scene::AssetCache assets;
  const core::Entity cam = render::find_camera(loaded.value(), scene::Eye::left);
  if (cam.is_null()) return fail("the scene has no left RigCamera");
  auto view = render::camera_view(loaded.value(), cam, w, h);
  if (!view) return fail(view.error().message);
  std::vector<double> ms;
  for (int i = 0; i < frames; ++i) {
    auto r = renderer.value()->render(loaded.value(), assets, view.value(), nullptr);
    if (!r) return fail(r.error().message);
    ms.push_back(r.value().raster_gpu_ms);
    if ((i + 1) % 5 == 0 || i + 1 == frames)
      core::log_info("bench raster: frame " + std::to_string(i + 1) + "/" + std::to_string(frames));
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  nlohmann::ordered_json doc = {{"bench", "raster"},
                                {"scene", a.positional[0]},
                                {"device", ctx.value()->device_name()},
                                {"width_px", w},
                                {"height_px", h},
                                {"frames", frames},
                                {"raster_gpu_ms_median", sorted[sorted.size() / 2]},
                                {"raster_gpu_ms_min", sorted.front()},
                                {"raster_gpu_ms_max", sorted.back()},
                                {"raster_gpu_ms", ms}};
  const std::string text = doc.dump(2) + "\n";
  if (a.options.count("--json")) {
    if (auto s = core::write_text_file_atomically(a.options.at("--json"), text); !s)
      return fail(s.error().message);
  }
  std::fputs(text.c_str(), stdout);
  return 0;
}

int cmd_bench_render(const Args& a) {
  eval::RenderBenchOptions o;
  o.scene = a.positional.empty() ? fs::path("content/eval/scene_a_slats.mrscene")
                                 : fs::path(a.positional[0]);
  if (a.positional.size() > 1) return fail("usage: mrfs bench render [<scene>] [--json <file>]");
  if (a.options.count("--json")) o.json = a.options.at("--json");
  if (!parse_count(a, "--frames", o.frames)) return fail("--frames: expected a count");
  if (!parse_count(a, "--focal-images", o.focal_images))
    return fail("--focal-images: expected a count");
  if (a.options.count("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return fail("--size: expected WxH");
  if (a.has("--methods")) o.methods = split_list(a.options.at("--methods"));
  return run_with_context([&](gpu::Context& ctx) { return eval::bench_render(ctx, o); });
}

int cmd_eval_render(const Args& a) {
  eval::RenderEvalOptions o;
  for (const auto& p : a.positional) o.scenes.emplace_back(p);
  if (o.scenes.empty()) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("content/eval", ec))  // not the mix_ scenes
      if (e.path().extension() == ".mrscene" && e.path().filename().string().rfind("scene_", 0) == 0)
        o.scenes.push_back(e.path());
    std::sort(o.scenes.begin(), o.scenes.end());
    if (o.scenes.empty())
      return fail(
          "eval render: no scenes given and none in content/eval (run from the "
          "repository root or name the scenes)");
  }
  if (a.options.count("--json")) o.json = a.options.at("--json");
  if (a.options.count("--report")) o.report = a.options.at("--report");
  if (a.options.count("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return fail("--size: expected WxH");
  if (!parse_count(a, "--focal-images", o.focal_images))
    return fail("--focal-images: expected a count");
  if (!parse_count(a, "--accum-grid", o.accum_grid)) return fail("--accum-grid: expected a count");
  if (!parse_count(a, "--timing-runs", o.timing_runs))
    return fail("--timing-runs: expected a count");
  if (a.options.count("--focus-range")) {
    const std::string range = a.options.at("--focus-range");
    const size_t colon = range.find(':');
    if (colon == std::string::npos || !parse_number(range.substr(0, colon), o.near_D) ||
        !parse_number(range.substr(colon + 1), o.far_D))
      return fail("--focus-range: expected <near_D>:<far_D>, e.g. 4:0.67");
  }
  return run_with_context([&](gpu::Context& ctx) { return eval::eval_render(ctx, o); });
}

int cmd_display(const Args& a) {
  if (a.positional.size() != 1 || !a.options.count("--out"))
    return fail(
        "usage: mrfs display <capture dir | stack.exr> --out <dir> "
        "(--vergence D | --gaze <trace.csv>)");
  pipeline::DisplayRunOptions o;
  o.input = a.positional[0];
  o.out = a.options.at("--out");
  if (a.options.count("--layout")) o.layout = a.options.at("--layout");
  if (a.options.count("--gaze")) o.gaze = a.options.at("--gaze");
  if (a.options.count("--vergence")) {
    double v;
    if (!parse_number(a.options.at("--vergence"), v) || v < 0)
      return fail("--vergence: expected a distance in diopters");
    o.vergence_D = v;
  }
  if (a.options.count("--solver")) o.solver = a.options.at("--solver");
  if (a.options.count("--iterations")) {
    double v;
    if (!parse_number(a.options.at("--iterations"), v) || v < 0 || v != std::floor(v))
      return fail("--iterations: expected a count");
    o.iterations = int(v);
  }
  if (!parse_count(a, "--frames", o.frames)) return fail("--frames: expected a count");
  if (!parse_option(a, "--fps", o.fps) || !(o.fps > 0)) return fail("--fps: expected a rate");
  if (a.options.count("--perceive") && !parse_list(a.options.at("--perceive"), o.perceive_D))
    return fail("--perceive: expected distances in diopters, e.g. 1.5,2.0");
  auto ctx = make_context();
  if (!ctx) return fail(ctx.error().message);
  auto r = pipeline::run_display(*ctx.value(), o);
  if (!r) return fail(r.error().message);
  for (const auto& f : r.value().files) std::printf("wrote %s\n", f.string().c_str());
  std::printf("display: %d frames on %s\n", r.value().frames, ctx.value()->device_name().c_str());
  if (ctx.value()->validation_error_count() > 0) return fail("Vulkan validation reported errors");
  return 0;
}

int cmd_eval_decompose(const Args& a) {
  eval::DecomposeEvalOptions o;
  if (a.positional.size() > 1) return fail("usage: mrfs eval decompose [<scene>] [--json <file>]");
  if (!a.positional.empty()) o.scene = a.positional[0];
  if (a.options.count("--json")) o.json = a.options.at("--json");
  if (a.options.count("--report")) o.report = a.options.at("--report");
  if (a.options.count("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return fail("--size: expected WxH");
  if (!parse_count(a, "--iterations", o.iterations)) return fail("--iterations: expected a count");
  if (!parse_count(a, "--timing-runs", o.timing_runs))
    return fail("--timing-runs: expected a count");
  if (!parse_option(a, "--vergence", o.vergence_D)) return fail("--vergence: expected diopters");
  if (!parse_option(a, "--tracker-error", o.tracker_error_D))
    return fail("--tracker-error: expected diopters");
  return run_with_context([&](gpu::Context& ctx) { return eval::eval_decompose(ctx, o); });
}

int cmd_bench_decompose(const Args& a) {
  eval::DecomposeBenchOptions o;
  if (a.positional.size() > 1) return fail("usage: mrfs bench decompose [<scene>] [--json <file>]");
  if (!a.positional.empty()) o.scene = a.positional[0];
  if (a.options.count("--json")) o.json = a.options.at("--json");
  if (a.options.count("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return fail("--size: expected WxH");
  if (!parse_count(a, "--iterations", o.iterations)) return fail("--iterations: expected a count");
  if (!parse_count(a, "--runs", o.runs)) return fail("--runs: expected a count");
  return run_with_context([&](gpu::Context& ctx) { return eval::bench_decompose(ctx, o); });
}

// The shared keyboard sweep, when the checkout has the shared data beside it.
fs::path default_keyboard() {
  const fs::path p = "../shared/data/focalstack-keyboard";
  return core::is_folder(p) ? p : fs::path();
}

bool parse_counts(const std::string& s, std::vector<int>& out) {
  std::vector<double> v;
  if (!parse_list(s, v)) return false;
  out.clear();
  for (double d : v) {
    if (d != std::floor(d) || d < 1) return false;
    out.push_back(int(d));
  }
  return true;
}

// --patch-size N, --patch-stride N, --sparse-min-width N, --refine-steps N and
// --pyramid-levels N (1: a single level, as in the paper).
const char* const patchmatch_usage =
    "--patch-size, --patch-stride, --sparse-min-width, --refine-steps, --pyramid-levels: "
    "expected a count";
bool parse_patchmatch(const Args& a, motion::PatchMatchOptions& o) {
  if (!parse_count(a, "--patch-size", o.patch_size)) return false;
  if (!parse_count(a, "--patch-stride", o.patch_stride)) return false;
  if (!parse_count(a, "--sparse-min-width", o.sparse_min_width)) return false;
  if (!parse_count(a, "--refine-steps", o.refine_steps)) return false;
  if (!parse_count(a, "--pyramid-levels", o.max_levels)) return false;
  return true;
}

int cmd_eval_motion(const Args& a) {
  eval::MotionEvalOptions o;
  for (const auto& p : a.positional) o.scenes.emplace_back(p);
  if (o.scenes.empty())
    for (const char* s : {"moving_desk", "pendulums", "orbit", "drift", "crowd"})
      o.scenes.emplace_back(std::string("content/synthetic/") + s + ".mrscene");
  if (a.has("--json")) o.json = a.options.at("--json");
  if (a.has("--report")) o.report = a.options.at("--report");
  o.keyboard = a.has("--keyboard") ? fs::path(a.options.at("--keyboard")) : default_keyboard();
  if (a.has("--size") && !parse_size(a.options.at("--size"), o.width, o.height))
    return fail("--size: expected WxH");
  if (!parse_count(a, "--accum-grid", o.accum_grid)) return fail("--accum-grid: expected a count");
  if (!parse_count(a, "--stacks", o.stacks)) return fail("--stacks: expected a count");
  if (!parse_patchmatch(a, o.patchmatch))
    return fail(patchmatch_usage);
  if (a.has("--focal-images") && !parse_counts(a.options.at("--focal-images"), o.focal_images))
    return fail("--focal-images: expected counts, e.g. 2,3,5,7");
  if (a.has("--intervals")) {
    o.intervals_D.clear();
    if (!parse_list(a.options.at("--intervals"), o.intervals_D))
      return fail("--intervals: expected diopters, e.g. 0.1,0.3,0.6");
  }
  if (a.has("--methods")) {
    o.methods.clear();
    for (const std::string& name : split_list(a.options.at("--methods"))) {
      auto m = motion::parse_flow_method(name);
      if (!m) return fail("--methods: " + m.error().message);
      o.methods.push_back(m.value());
    }
  }
  if (a.has("--timing-sizes")) {
    o.timing_sizes.clear();
    for (const std::string& size : split_list(a.options.at("--timing-sizes"))) {
      int w = 0, h = 0;
      if (!parse_size(size, w, h)) return fail("--timing-sizes: expected WxH,WxH,...");
      o.timing_sizes.push_back({w, h});
    }
  }
  return run_with_context([&](gpu::Context& ctx) { return eval::eval_motion(ctx, o); });
}

int cmd_eval_mix(const Args& a) {
  eval::MixEvalOptions o;
  for (const auto& p : a.positional) o.scenes.emplace_back(p);
  if (o.scenes.empty())
    for (const char* s : {"mix_a_post", "mix_b_plate", "mix_c_rods"})
      o.scenes.emplace_back(std::string("content/eval/") + s + ".mrscene");
  if (a.has("--json")) o.json = a.options.at("--json");
  if (a.has("--report")) o.report = a.options.at("--report");
  if (a.has("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return fail("--size: expected WxH");
  if (!parse_count(a, "--focal-images", o.focal_images))
    return fail("--focal-images: expected a count");
  if (!parse_count(a, "--accum-grid", o.accum_grid)) return fail("--accum-grid: expected a count");
  return run_with_context([&](gpu::Context& ctx) { return eval::eval_mix(ctx, o); });
}

int cmd_bench_mix(const Args& a) {
  eval::MixBenchOptions o;
  o.scene = a.positional.empty() ? fs::path("content/eval/mix_a_post.mrscene")
                                 : fs::path(a.positional[0]);
  if (a.positional.size() > 1) return fail("usage: mrfs bench mix [<scene>] [--json <file>]");
  if (a.has("--json")) o.json = a.options.at("--json");
  if (a.has("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return fail("--size: expected WxH");
  if (!parse_count(a, "--focal-images", o.focal_images))
    return fail("--focal-images: expected a count");
  if (!parse_count(a, "--runs", o.runs)) return fail("--runs: expected a count");
  return run_with_context([&](gpu::Context& ctx) { return eval::bench_mix(ctx, o); });
}

int cmd_bench_motion(const Args& a) {
  eval::MotionBenchOptions o;
  if (a.has("--json")) o.json = a.options.at("--json");
  o.keyboard = a.has("--keyboard") ? fs::path(a.options.at("--keyboard")) : default_keyboard();
  if (a.has("--size") && !parse_size(a.options.at("--size"), o.width, o.height))
    return fail("--size: expected WxH");
  if (a.has("--focal-images") && !parse_counts(a.options.at("--focal-images"), o.focal_images))
    return fail("--focal-images: expected counts, e.g. 2,3,5,7");
  if (!parse_patchmatch(a, o.patchmatch))
    return fail(patchmatch_usage);
  return run_with_context([&](gpu::Context& ctx) { return eval::bench_motion(ctx, o); });
}

int cmd_eval_display(const Args& a) {
  eval::DisplayEvalOptions o;
  for (const auto& p : a.positional) o.scenes.emplace_back(p);
  if (o.scenes.empty())
    o.scenes = {"content/eval/scene_a_slats.mrscene", "content/eval/scene_b_perforated.mrscene"};
  if (a.options.count("--json")) o.json = a.options.at("--json");
  if (a.options.count("--report")) o.report = a.options.at("--report");
  if (a.options.count("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return fail("--size: expected WxH");
  if (!parse_count(a, "--iterations", o.iterations)) return fail("--iterations: expected a count");
  if (!parse_option(a, "--vergence", o.vergence_D)) return fail("--vergence: expected diopters");
  if (!parse_count(a, "--max-cpd", o.max_cpd)) return fail("--max-cpd: expected a count");
  if (!parse_count(a, "--grating-iterations", o.grating_iterations))
    return fail("--grating-iterations: expected a count");
  if (!parse_option(a, "--offset-step", o.offset_step_D))
    return fail("--offset-step: expected diopters");
  return run_with_context([&](gpu::Context& ctx) { return eval::eval_display(ctx, o); });
}

// Each verb's handler, by its name in cli.cpp's declarations.
const std::map<std::string, int (*)(const Args&)>& handlers() {
  static const std::map<std::string, int (*)(const Args&)> h = {
      {"run", cmd_run},
      {"bundle", cmd_bundle},
      {"deploy", cmd_deploy},
      {"bench run", cmd_bench_run},
      {"play", cmd_play},
      {"display", cmd_display},
      {"record", cmd_record},
      {"signal", cmd_signal},
      {"scene import", cmd_scene_import},
      {"capture import", cmd_capture_import},
      {"calibrate lens", cmd_calibrate_lens},
      {"bench capture", cmd_bench_capture},
      {"bench raster", cmd_bench_raster},
      {"bench render", cmd_bench_render},
      {"bench decompose", cmd_bench_decompose},
      {"bench motion", cmd_bench_motion},
      {"bench mix", cmd_bench_mix},
      {"eval render", cmd_eval_render},
      {"eval decompose", cmd_eval_decompose},
      {"eval display", cmd_eval_display},
      {"eval motion", cmd_eval_motion},
      {"eval mix", cmd_eval_mix},
  };
  return h;
}
}  // namespace

int main(int argc, char** argv) {
  core::keep_freed_memory();
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(usage_text().c_str(), argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (!std::strcmp(argv[1], "--version")) {
    std::printf("mrfs %s\n", MRFS_VERSION);
    return 0;
  }
  const VerbSpec* verb = find_verb(argc, argv);
  if (!verb) {
    std::fprintf(stderr, "mrfs: '%s%s%s' is not a command\n\n%s", argv[1], argc > 2 ? " " : "",
                 argc > 2 ? argv[2] : "", usage_text().c_str());
    return 2;
  }
  auto parsed = parse_verb_args(*verb, argc, argv);
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  try {
    return handlers().at(verb->verb)(std::get<Args>(parsed));
  } catch (const std::exception& e) {
    return fail(std::string("internal error: ") + e.what());
  }
}
