#include "runtime/eval/render_eval.h"
#include "runtime/pipeline/mr_stack.h"
#include "runtime/eval/report_support.h"

#include <sys/resource.h>
#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/image/metrics.h"
#include "engine/image/png_io.h"
#include "engine/render/focal_stack.h"
#include "engine/scene/scene_file.h"
#include "runtime/rig/capture_folder.h"

namespace mrfs::eval {
// The evaluations drive the product path's stages.
using namespace mrfs::pipeline;
namespace fs = std::filesystem;
using core::make_error;
using nlohmann::ordered_json;
using scene::CocFilter;
using scene::FocalStackMethod;

std::vector<double> focus_sweep(double near_D, double far_D, int count) {
  std::vector<double> focus;
  for (int i = 0; i < count; ++i)
    focus.push_back(count == 1 ? near_D : near_D + (far_D - near_D) * i / (count - 1));
  return focus;
}

namespace {

// The setup for the scene's left camera and settings, with `method` and `filter`.
core::Result<render::FocalStackSetup> scene_setup(scene::Scene& s, int width, int height,
                                                  const std::vector<double>& focus,
                                                  FocalStackMethod method, CocFilter filter) {
  auto setup = render::focal_stack_setup(s, scene::Eye::left, focus, width, height);
  if (!setup) return setup.error();
  setup.value().settings.method = method;
  setup.value().settings.filter = filter;
  // Composited "over" the capture here (mr_frames), so no depth: the stacks are timed as DDC's,
  // which has none.
  setup.value().keep_depth = false;
  return setup;
}

// The capture frame nearest each focus distance, cover-fitted to width x height (RGB).
core::Result<std::vector<image::Image>> capture_backgrounds(scene::Scene& s,
                                                            const std::vector<double>& focus,
                                                            int width, int height) {
  auto capture = capture_stack(s, width, height);
  if (!capture) return capture.error();
  const image::FocalStack& c = capture.value();
  std::vector<image::Image> out;
  for (double f : focus) {
    size_t best = 0;
    for (size_t i = 0; i < c.size(); ++i)
      if (std::abs(c.focus_D[i] - f) < std::abs(c.focus_D[best] - f)) best = i;
    out.push_back(c.images[best]);
  }
  return out;
}

// The render composited over the captured background, sRGB-encoded in [0, 1]: what is judged.
std::vector<image::Image> mr_frames(const image::FocalStack& stack,
                                    const std::vector<image::Image>& backgrounds) {
  std::vector<image::Image> out;
  for (size_t i = 0; i < stack.size(); ++i) {
    image::Image frame = image::over(stack.images[i], backgrounds[i]);
    for (float& v : frame.pixels) v = image::linear_to_srgb(v);
    out.push_back(std::move(frame));
  }
  return out;
}

struct Quality {
  double psnr = 0, ssim = 0;
  std::vector<double> psnr_per_image;
};

Quality quality(const std::vector<image::Image>& frames, const std::vector<image::Image>& truth) {
  Quality q;
  for (size_t i = 0; i < frames.size(); ++i) {
    const double p = image::psnr(frames[i], truth[i], 1.0);
    q.psnr_per_image.push_back(p);
    q.psnr += p / double(frames.size());
    q.ssim += image::ssim(frames[i], truth[i], 1.0) / double(frames.size());
  }
  return q;
}

core::Result<render::RenderedFocalStack> run_method(Renderers& r, scene::Scene& s,
                                                    scene::AssetCache& assets, int width,
                                                    int height, const std::vector<double>& focus,
                                                    FocalStackMethod method, CocFilter filter,
                                                    int accum_grid = 0) {
  auto setup = scene_setup(s, width, height, focus, method, filter);
  if (!setup) return setup.error();
  if (accum_grid > 0) setup.value().settings.accum_grid = accum_grid;
  return r.focal->render(s, assets, scene::Eye::left, setup.value());
}

// The median over runs of one timing field.
template <typename Field>
double median_of(const std::vector<render::FocalStackTimings>& runs, Field field) {
  std::vector<double> v;
  for (const auto& t : runs) v.push_back(field(t));
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// run_method `runs` times (at least once): the first run's images with each stage's median
// time, so that one slow or fast run (lavapipe shares the CPU with everything else) does not
// decide a ratio.
core::Result<render::RenderedFocalStack> run_timed(Renderers& r, scene::Scene& s,
                                                   scene::AssetCache& assets, int width,
                                                   int height, const std::vector<double>& focus,
                                                   FocalStackMethod method, CocFilter filter,
                                                   int runs) {
  auto first = run_method(r, s, assets, width, height, focus, method, filter);
  if (!first) return first.error();
  std::vector<render::FocalStackTimings> timings = {first.value().gpu};
  for (int i = 1; i < runs; ++i) {
    auto again = run_method(r, s, assets, width, height, focus, method, filter);
    if (!again) return again.error();
    timings.push_back(again.value().gpu);
  }
  render::FocalStackTimings& t = first.value().gpu;
  t.views_ms = median_of(timings, [](const auto& x) { return x.views_ms; });
  t.mpi_ms = median_of(timings, [](const auto& x) { return x.mpi_ms; });
  t.dilate_ms = median_of(timings, [](const auto& x) { return x.dilate_ms; });
  t.filter_ms = median_of(timings, [](const auto& x) { return x.filter_ms; });
  return first;
}
}  // namespace

core::Result<std::string> eval_render(gpu::Context& ctx, const RenderEvalOptions& o) {
  if (o.scenes.empty()) return make_error("eval render: no scenes given");
  auto renderers = make_renderers(ctx);
  if (!renderers) return renderers.error();
  Renderers& r = renderers.value();
  const std::vector<double> focus = focus_sweep(o.near_D, o.far_D, o.focal_images);
  if (auto s = ensure_folder(o.report); !s) return s.error();
  ordered_json doc = {{"eval", "render"},
                      {"device", ctx.device_name()},
                      {"width_px", o.width_px},
                      {"height_px", o.height_px},
                      {"focus_D", focus},
                      {"accum_grid", o.accum_grid},
                      {"accum_views", 0},
                      {"timing_runs", o.timing_runs},
                      {"metric_space", "sRGB-encoded composite over the capture frame"},
                      {"scenes", ordered_json::array()}};
  std::string table = "| scene | metric | DDC | Five | Stereo |\n|---|---|---|---|---|\n";
  std::string crops_md;
  {
    // One untimed run of every timed configuration first, so that no timing carries one-off
    // costs (pipeline and memory warm-up, lazily compiled shader variants).
    auto first = scene::load_scene(o.scenes.front());
    if (!first) return first.error();
    scene::AssetCache assets;
    core::log_info("eval render: warm-up");
    for (auto method : {FocalStackMethod::ddc, FocalStackMethod::five, FocalStackMethod::stereo})
      for (auto filter : {CocFilter::sorted, CocFilter::naive, CocFilter::spans}) {
        auto warm =
            run_method(r, first.value(), assets, o.width_px, o.height_px, focus, method, filter);
        if (!warm) return make_error(o.scenes.front().string() + ": " + warm.error().message);
      }
  }
  for (const fs::path& path : o.scenes) {
    auto loaded = scene::load_scene(path);
    if (!loaded) return loaded.error();
    scene::Scene& s = loaded.value();
    scene::AssetCache assets;
    const std::string name = path.stem().string();
    core::log_info("eval render: " + name + ": capture backgrounds");
    auto backgrounds = capture_backgrounds(s, focus, o.width_px, o.height_px);
    if (!backgrounds) return make_error(path.string() + ": " + backgrounds.error().message);

    core::log_info("eval render: " + name + ": ground truth (accumulation buffer)");
    auto truth = run_method(r, s, assets, o.width_px, o.height_px, focus, FocalStackMethod::accum,
                            CocFilter::sorted, o.accum_grid);
    if (!truth) return make_error(path.string() + ": " + truth.error().message);
    doc["accum_views"] = truth.value().gpu.views / o.focal_images;
    const auto truth_frames = mr_frames(truth.value().stack, backgrounds.value());

    ordered_json methods;
    std::map<std::string, std::vector<image::Image>> frames_of;
    std::map<std::string, Quality> quality_of;
    for (auto [method, method_name] :
         {std::pair{FocalStackMethod::ddc, "ddc"}, std::pair{FocalStackMethod::five, "five"},
          std::pair{FocalStackMethod::stereo, "stereo"}}) {
      core::log_info(std::string("eval render: ") + name + ": " + method_name);
      auto sorted = run_timed(r, s, assets, o.width_px, o.height_px, focus, method,
                              CocFilter::sorted, o.timing_runs);
      if (!sorted) return make_error(path.string() + ": " + sorted.error().message);
      frames_of[method_name] = mr_frames(sorted.value().stack, backgrounds.value());
      const Quality q = quality(frames_of[method_name], truth_frames);
      quality_of[method_name] = q;
      ordered_json m = {{"psnr", q.psnr},
                        {"ssim", q.ssim},
                        {"psnr_per_image", q.psnr_per_image},
                        {"views", sorted.value().gpu.views},
                        {"ms_views", sorted.value().gpu.views_ms}};
      if (method == FocalStackMethod::ddc) {
        m["ms_filter"] = sorted.value().gpu.filter_ms;
      } else {
        auto naive = run_timed(r, s, assets, o.width_px, o.height_px, focus, method,
                               CocFilter::naive, o.timing_runs);
        if (!naive) return make_error(path.string() + ": " + naive.error().message);
        // The spans filter: the same disks summed row by row; its quality next to the paper's.
        auto spans = run_timed(r, s, assets, o.width_px, o.height_px, focus, method,
                               CocFilter::spans, o.timing_runs);
        if (!spans) return make_error(path.string() + ": " + spans.error().message);
        const Quality qs = quality(mr_frames(spans.value().stack, backgrounds.value()), truth_frames);
        m["psnr_spans"] = qs.psnr;
        m["ssim_spans"] = qs.ssim;
        m["ms_naive"] = naive.value().gpu.stack_ms();
        m["ms_sorted"] = sorted.value().gpu.stack_ms();
        m["ms_spans"] = spans.value().gpu.stack_ms();
        m["ms_stages_spans"] = {{"mpi", spans.value().gpu.mpi_ms},
                                {"dilate", spans.value().gpu.dilate_ms},
                                {"filter", spans.value().gpu.filter_ms}};
        m["ms_stages_sorted"] = {{"mpi", sorted.value().gpu.mpi_ms},
                                 {"dilate", sorted.value().gpu.dilate_ms},
                                 {"filter", sorted.value().gpu.filter_ms}};
        m["ms_stages_naive"] = {{"mpi", naive.value().gpu.mpi_ms},
                                {"dilate", naive.value().gpu.dilate_ms},
                                {"filter", naive.value().gpu.filter_ms}};
      }
      methods[method_name] = m;
    }
    doc["scenes"].push_back({{"name", name}, {"methods", methods}});
    table += "| " + name + " | PSNR dB | " + fixed(quality_of["ddc"].psnr, 2) + " | " +
             fixed(quality_of["five"].psnr, 2) + " | " + fixed(quality_of["stereo"].psnr, 2) +
             " |\n| | SSIM | " + fixed(quality_of["ddc"].ssim, 4) + " | " +
             fixed(quality_of["five"].ssim, 4) + " | " + fixed(quality_of["stereo"].ssim, 4) +
             " |\n| | GPU ms views + stack (naive / sorted / spans) | " +
             fixed(methods["ddc"]["ms_views"], 1) + " + " + fixed(methods["ddc"]["ms_filter"], 1) +
             " | " + fixed(methods["five"]["ms_views"], 1) + " + " +
             fixed(methods["five"]["ms_naive"], 1) + " / " + fixed(methods["five"]["ms_sorted"], 1) +
             " / " + fixed(methods["five"]["ms_spans"], 1) + " | " +
             fixed(methods["stereo"]["ms_views"], 1) + " + " +
             fixed(methods["stereo"]["ms_naive"], 1) + " / " +
             fixed(methods["stereo"]["ms_sorted"], 1) + " / " +
             fixed(methods["stereo"]["ms_spans"], 1) + " |\n| | PSNR dB with spans | | " +
             fixed(methods["five"]["psnr_spans"], 2) + " | " +
             fixed(methods["stereo"]["psnr_spans"], 2) + " |\n";

    if (!o.report.empty()) {
      // Centre crops at the nearest and farthest focus: ground truth, DDC, ours (five).
      const int w = std::max(1, o.width_px * 2 / 5), h = std::max(1, o.height_px * 2 / 5);
      const int x0 = (o.width_px - w) / 2, y0 = (o.height_px - h) / 2;
      std::vector<image::Image> cells;
      const std::vector<image::Image>* columns[] = {&truth_frames, &frames_of["ddc"],
                                                    &frames_of["five"]};
      for (size_t i : {size_t(0), focus.size() - 1})
        for (const auto* frames : columns) cells.push_back(image::crop((*frames)[i], x0, y0, w, h));
      const fs::path crops = o.report / (name + "_crops.png");
      if (auto st =
              image::write_png(crops, image::tile(cells, 3, 4, 1.0f), image::PngEncoding::raw);
          !st)
        return st.error();
      crops_md += "### " + name + "\n\n![" + name + "](" + crops.filename().string() +
                  ")\n\nRows: focus " + fixed(focus.front(), 2) + " D (near), " +
                  fixed(focus.back(), 2) + " D (far). Columns: ground truth (" +
                  std::to_string(truth.value().gpu.views / o.focal_images) +
                  " views), DDC, ours (five views, sorted). Centre crop " + std::to_string(w) +
                  "x" + std::to_string(h) + " px.\n\n";
    }
  }
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  if (!o.report.empty()) {
    const std::string md =
        "# Render evaluation (Table 1)\n\nDevice: " + ctx.device_name() + "; " +
        std::to_string(o.focal_images) + " focal images at " + std::to_string(o.width_px) + "x" +
        std::to_string(o.height_px) + ", focus " + fixed(o.near_D, 2) + "-" + fixed(o.far_D, 2) +
        " D; ground truth: accumulation over " + std::to_string(int(doc["accum_views"])) +
        " views (grid " + std::to_string(o.accum_grid) +
        ") each composited over the capture frame nearest its focus. PSNR/SSIM on sRGB "
        "values, averaged over the focal images. Times: GPU ms (timestamp queries), each stage "
        "the median of " + std::to_string(o.timing_runs) + " runs, all-in-focus views + focal "
        "stack (naive / sorted / spans CoC filtering; the PSNR and SSIM rows are the sorted "
        "filter's, the paper's).\n\n" +
        table +
        "\nThe paper (RTX 2080Ti, its own scenes): PSNR DDC 25.3-35.3 dB, ours 32.1-42.5 dB; "
        "SSIM DDC 0.889-0.984, ours 0.965-0.996.\n\n" +
        crops_md;
    if (auto s = core::write_text_file_atomically(o.report / "report.md", md); !s) return s.error();
  }
  return text;
}

core::Result<std::string> bench_render(gpu::Context& ctx, const RenderBenchOptions& o) {
  struct Config {
    FocalStackMethod method;
    CocFilter filter;
    const char* name;
  };
  const Config all[] = {{FocalStackMethod::ddc, CocFilter::sorted, "ddc"},
                        {FocalStackMethod::five, CocFilter::sorted, "five_sorted"},
                        {FocalStackMethod::five, CocFilter::naive, "five_naive"},
                        {FocalStackMethod::five, CocFilter::spans, "five_spans"},
                        {FocalStackMethod::stereo, CocFilter::sorted, "stereo_sorted"},
                        {FocalStackMethod::stereo, CocFilter::naive, "stereo_naive"},
                        {FocalStackMethod::stereo, CocFilter::spans, "stereo_spans"}};
  for (const std::string& name : o.methods)
    if (std::none_of(std::begin(all), std::end(all),
                     [&](const Config& c) { return name == c.name; }))
      return core::make_error("bench render: no method '" + name +
                              "'; the methods are ddc, five_sorted, five_naive, five_spans, "
                              "stereo_sorted, stereo_naive and stereo_spans");
  std::vector<Config> configs;  // in the order above, whatever the order asked for
  for (const Config& c : all)
    if (o.methods.empty() || std::count(o.methods.begin(), o.methods.end(), c.name) > 0)
      configs.push_back(c);
  auto loaded = scene::load_scene(o.scene);
  if (!loaded) return loaded.error();
  scene::Scene& s = loaded.value();
  scene::AssetCache assets;
  auto raster = render::Renderer::create(ctx);
  if (!raster) return raster.error();
  const std::vector<double> focus = focus_sweep(4.0, 0.67, o.focal_images);
  ordered_json doc = {{"bench", "render"},           {"scene", o.scene.string()},
                      {"device", ctx.device_name()}, {"width_px", o.width_px},
                      {"height_px", o.height_px},    {"focal_images", o.focal_images},
                      {"frames", o.frames},          {"methods", ordered_json::array()}};
  for (const Config& c : configs) {
    // A fresh focal-stack renderer per method, so its allocations fall inside the measurement.
    const uint64_t before = gpu::memory_stats().allocated_bytes;
    gpu::reset_peak_memory();
    auto focal = render::FocalStackRenderer::create(ctx, *raster.value());
    if (!focal) return focal.error();
    auto setup = scene_setup(s, o.width_px, o.height_px, focus, c.method, c.filter);
    if (!setup) return setup.error();
    std::vector<render::FocalStackTimings> runs;
    for (int i = 0; i < o.frames; ++i) {
      auto r = focal.value()->render(s, assets, scene::Eye::left, setup.value());
      if (!r) return r.error();
      runs.push_back(r.value().gpu);
      core::log_info(std::string("bench render: ") + c.name + " run " + std::to_string(i + 1) +
                     "/" + std::to_string(o.frames));
    }
    auto median = [&](auto field) { return median_of(runs, field); };
    // Every frame's stages too: lavapipe shares the CPU, and the spread tells how far a median
    // can be trusted.
    ordered_json per_frame = {{"ms_mpi", ordered_json::array()},
                              {"ms_dilate", ordered_json::array()},
                              {"ms_filter", ordered_json::array()},
                              {"ms_stack", ordered_json::array()}};
    for (const auto& t : runs) {
      per_frame["ms_mpi"].push_back(t.mpi_ms);
      per_frame["ms_dilate"].push_back(t.dilate_ms);
      per_frame["ms_filter"].push_back(t.filter_ms);
      per_frame["ms_stack"].push_back(t.stack_ms());
    }
    const auto memory = gpu::memory_stats();
    doc["methods"].push_back(
        {{"name", c.name},
         {"planes", setup.value().settings.mpi_planes},
         {"views", runs[0].views},
         {"ms_views", median([](const auto& t) { return t.views_ms; })},
         {"ms_mpi", median([](const auto& t) { return t.mpi_ms; })},
         {"ms_dilate", median([](const auto& t) { return t.dilate_ms; })},
         {"ms_filter", median([](const auto& t) { return t.filter_ms; })},
         {"ms_stack", median([](const auto& t) { return t.stack_ms(); })},
         {"peak_gpu_mib", double(memory.peak_allocated_bytes) / 1048576.0},
         {"focal_stack_gpu_mib", double(memory.peak_allocated_bytes - before) / 1048576.0},
         {"per_frame", per_frame}});
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  doc["peak_host_rss_mib"] = double(usage.ru_maxrss) / 1024.0;
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto st = core::write_text_file_atomically(o.json, text); !st) return st.error();
  return text;
}

}  // namespace mrfs::eval
