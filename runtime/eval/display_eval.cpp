#include "runtime/eval/display_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <numbers>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/image/metrics.h"
#include "engine/image/plot.h"
#include "engine/image/png_io.h"
#include "engine/optics/perceived.h"
#include "engine/render/renderer.h"
#include "engine/scene/scene_file.h"
#include "runtime/display/decomposer.h"
#include "runtime/pipeline/mr_stack.h"
#include "runtime/eval/report_support.h"

namespace mrfs::eval {
// The evaluations drive the product path's stages.
using namespace mrfs::pipeline;
namespace fs = std::filesystem;
using core::make_error;
using display::Layout;
using display::Solver;
using nlohmann::ordered_json;

namespace {
Layout eval_layout(int panels, double volume_D, int width, int height) {
  Layout l;
  l.panels = panels;
  l.volume_D = volume_D;
  l.processing_width_px = width;
  l.processing_height_px = height;
  return l;
}

// The layouts of the paper's Fig. 11 and Table 2, the varifocal display first.
std::vector<Layout> paper_layouts(int width, int height, bool with_varifocal) {
  std::vector<Layout> out;
  if (with_varifocal) out.push_back(eval_layout(1, 0.0, width, height));
  out.push_back(eval_layout(2, 0.6, width, height));
  out.push_back(eval_layout(3, 0.6, width, height));
  out.push_back(eval_layout(3, 1.2, width, height));
  return out;
}

struct Quality {
  double psnr = 0, ssim = 0;
};

// The focal stack as the metrics see it: each image sRGB-encoded (computed once per target).
struct Judged {
  std::vector<double> focus_D;
  std::vector<image::Image> srgb_images;
};
Judged judged(const image::FocalStack& target) {
  Judged j{target.focus_D, {}};
  for (const image::Image& img : target.images) j.srgb_images.push_back(srgb(img));
  return j;
}

// Mean PSNR / SSIM (sRGB) of what the eye sees at each focal image's distance against it.
Quality perceived_quality(const display::PanelImages& panels, const Layout& layout,
                          const Judged& target) {
  std::vector<std::future<Quality>> parts;
  for (size_t i = 0; i < target.focus_D.size(); ++i)
    parts.push_back(std::async(std::launch::async, [&, i] {
      const image::Image seen = srgb(display::perceive(panels, layout, target.focus_D[i]));
      const image::Image& truth = target.srgb_images[i];
      return Quality{image::psnr(seen, truth, 1.0), image::ssim(seen, truth, 1.0)};
    }));
  Quality q;
  for (auto& p : parts) {
    const Quality one = p.get();
    q.psnr += one.psnr / double(target.focus_D.size());
    q.ssim += one.ssim / double(target.focus_D.size());
  }
  return q;
}

core::Status write_plot(const fs::path& path, std::vector<image::Image> plots) {
  const image::Image sheet = image::tile(plots, int(plots.size()), 0, 1.0f);
  return image::write_png(path, sheet, image::PngEncoding::raw);
}

// The MR focal stack of a scene file at the given distances, with its capture.
core::Result<image::FocalStack> scene_stack(Renderers& r, const fs::path& path,
                                            const std::vector<double>& focus, int width,
                                            int height) {
  auto loaded = scene::load_scene(path);
  if (!loaded) return loaded.error();
  scene::AssetCache assets;
  auto capture = capture_stack(loaded.value(), width, height);
  if (!capture) return make_error(path.string() + ": " + capture.error().message);
  auto stack =
      mr_focal_stack(r, loaded.value(), assets, capture.value(), focus, width, height);
  if (!stack) return make_error(path.string() + ": " + stack.error().message);
  return stack;
}

const std::array<float, 3> palette[] = {
    {0.85f, 0.2f, 0.15f}, {0.1f, 0.35f, 0.8f}, {0.1f, 0.6f, 0.25f}, {0.55f, 0.25f, 0.7f}};
}  // namespace

// ---------------------------------------------------------------------------------------------
// eval decompose

namespace {
struct Convergence {
  std::vector<double> psnr, ssim;
};

// The schedules compared: plain SART, the paper's weighted SART (every iteration weighted), and
// the product's default (the first weighted_iterations weighted, then plain).
struct Schedule {
  const char* key;
  const char* label;
  int weighted_iterations;  // -1: all
};
const Schedule schedules[] = {{"sart", "SART", 0},
                              {"weighted", "weighted SART", -1},
                              {"weighted_then_plain", "3 weighted, then SART", 3}};

core::Result<Convergence> convergence(gpu::Context& ctx, Layout layout, const Schedule& schedule,
                                      const image::FocalStack& target, const Judged& truth,
                                      int iterations) {
  layout.solver = schedule.weighted_iterations == 0 ? Solver::sart : Solver::weighted_sart;
  layout.iterations = iterations;
  layout.weighted_iterations =
      schedule.weighted_iterations < 0 ? iterations : schedule.weighted_iterations;
  auto d = display::Decomposer::create(ctx, layout);
  if (!d) return d.error();
  Convergence c;
  display::Decomposer::Options o;
  o.on_iteration = [&](int it, const display::PanelImages& p) {
    const Quality q = perceived_quality(p, layout, truth);
    c.psnr.push_back(q.psnr);
    c.ssim.push_back(q.ssim);
    if (it == 1 || it % 10 == 0)
      core::log_info(std::string("eval decompose: ") + schedule.key + " iteration " +
                     std::to_string(it) + "/" + std::to_string(iterations) + ": PSNR " +
                     fixed(q.psnr, 2) + " dB, SSIM " + fixed(q.ssim, 4));
  };
  auto r = d.value()->decompose(target, o);
  if (!r) return r.error();
  return c;
}

struct Timing {
  double precompute_ms = 0, iteration_ms = 0;
};

core::Result<Timing> time_sart(gpu::Context& ctx, Layout layout, Solver solver,
                               const image::FocalStack& target, int iterations, int runs) {
  layout.solver = solver;
  layout.iterations = iterations;
  layout.weighted_iterations = iterations;  // time weighted iterations only
  auto d = display::Decomposer::create(ctx, layout);
  if (!d) return d.error();
  std::vector<double> pre, it;
  for (int run = 0; run <= runs; ++run) {  // run 0 warms up, untimed
    auto r = d.value()->decompose(target);
    if (!r) return r.error();
    if (run == 0) continue;
    pre.push_back(r.value().timings.precompute_ms);
    it.push_back(r.value().timings.iteration_ms());
  }
  return Timing{median(pre), median(it)};
}

// Table 2: per layout, median precompute and iteration times of both SART variants and the
// fourier solve's time, on dense stacks (0.1 D) of the scene's capture at width x height (the
// content does not change the work).
core::Result<ordered_json> time_layouts(gpu::Context& ctx, const fs::path& scene_path, int width,
                                        int height, double vergence_D, int iterations, int runs) {
  auto loaded = scene::load_scene(scene_path);
  if (!loaded) return loaded.error();
  auto capture = capture_stack(loaded.value(), width, height);
  if (!capture) return make_error(scene_path.string() + ": " + capture.error().message);
  ordered_json timing = ordered_json::array();
  for (Layout l : paper_layouts(width, height, false)) {
    l = display::centred_at(l, vergence_D);
    auto stack = display::resample_stack(capture.value(), display::stack_focus_D(l));
    if (!stack) return stack.error();
    ordered_json entry = {{"layout", display::layout_name(l)},
                          {"focal_images", stack.value().size()}};
    for (auto [solver, key] :
         {std::pair{Solver::sart, "sart"}, {Solver::weighted_sart, "weighted"}}) {
      core::log_info("timing " + display::layout_name(l) + " " + key);
      auto t = time_sart(ctx, l, solver, stack.value(), iterations, runs);
      if (!t) return t.error();
      entry[key] = {{"precompute_ms", t.value().precompute_ms},
                    {"iteration_ms", t.value().iteration_ms}};
    }
    Layout f = l;
    f.solver = Solver::fourier;
    f.iterations = 0;
    auto d = display::Decomposer::create(ctx, f);
    if (!d) return d.error();
    std::vector<double> ms;
    for (int run = 0; run <= runs; ++run) {  // run 0 builds the plan and warms up, untimed
      auto r = d.value()->decompose(stack.value());
      if (!r) return r.error();
      if (run > 0) ms.push_back(r.value().timings.fourier_ms);
    }
    entry["fourier"] = {{"ms", median(ms)}, {"where", "CPU, wall time"}};
    timing.push_back(entry);
  }
  return timing;
}
}  // namespace

core::Result<std::string> bench_decompose(gpu::Context& ctx, const DecomposeBenchOptions& o) {
  auto timing =
      time_layouts(ctx, o.scene, o.width_px, o.height_px, o.vergence_D, o.iterations, o.runs);
  if (!timing) return timing.error();
  const ordered_json doc = {
      {"bench", "decompose"},   {"device", ctx.device_name()}, {"scene", o.scene.string()},
      {"width_px", o.width_px}, {"height_px", o.height_px},    {"iterations", o.iterations},
      {"runs", o.runs},         {"layouts", timing.value()}};
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  return text;
}

core::Result<std::string> eval_decompose(gpu::Context& ctx, const DecomposeEvalOptions& o) {
  if (auto s = ensure_folder(o.report); !s) return s.error();
  auto renderers = make_renderers(ctx);
  if (!renderers) return renderers.error();
  Layout layout = display::centred_at(eval_layout(2, 0.6, o.width_px, o.height_px),
                                      o.vergence_D + o.tracker_error_D);
  const std::vector<double> focus = display::stack_focus_D(layout);
  core::log_info("eval decompose: rendering the MR focal stack of " + o.scene.string());
  auto target = scene_stack(renderers.value(), o.scene, focus, o.width_px, o.height_px);
  if (!target) return target.error();

  ordered_json doc = {
      {"eval", "decompose"},
      {"device", ctx.device_name()},
      {"scene", o.scene.string()},
      {"width_px", o.width_px},
      {"height_px", o.height_px},
      {"layout", display::layout_name(layout)},
      {"vergence_D", o.vergence_D},
      {"tracker_error_D", o.tracker_error_D},
      {"center_D", layout.center_D},
      {"focus_D", focus},
      {"metric_space", "sRGB, perceived image vs focal image, mean over the stack"}};
  ordered_json conv;
  std::map<std::string, Convergence> curves;
  const Judged truth = judged(target.value());
  for (const Schedule& schedule : schedules) {
    auto c = convergence(ctx, layout, schedule, target.value(), truth, o.iterations);
    if (!c) return c.error();
    conv[schedule.key] = {{"psnr", c.value().psnr}, {"ssim", c.value().ssim}};
    curves[schedule.key] = c.value();
  }
  // The fourier solver alone, and followed by one SART iteration (the refinement the clamp
  // calls for); times: CPU wall time of the solve plus GPU time of the refinement.
  for (int refine : {0, 1}) {
    Layout f = layout;
    f.solver = Solver::fourier;
    f.iterations = refine;
    auto d = display::Decomposer::create(ctx, f);
    if (!d) return d.error();
    std::vector<double> ms;
    display::PanelImages best;
    for (int run = 0; run < 3; ++run) {
      auto r = d.value()->decompose(target.value());
      if (!r) return r.error();
      const auto& t = r.value().timings;
      ms.push_back(t.fourier_ms + (refine ? t.precompute_ms + t.iterations_ms : 0.0));
      best = std::move(r.value());
    }
    const Quality q = perceived_quality(best, f, truth);
    const char* key = refine ? "fourier_refined" : "fourier";
    conv[key] = {
        {"psnr", q.psnr},
        {"ssim", q.ssim},
        {"ms", median(ms)},
        {"refine_iterations", refine},
        {"where", refine ? "CPU solve (OpenCV DFT, wall time) + GPU weighted SART iteration"
                         : "CPU (OpenCV DFT), wall time"}};
    core::log_info(std::string("eval decompose: ") + key + ": PSNR " + fixed(q.psnr, 2) +
                   " dB, SSIM " + fixed(q.ssim, 4) + ", " + fixed(median(ms), 1) + " ms");
    if (!o.report.empty() && refine == 0) {
      std::vector<image::Image> panels;
      for (const auto& p : best.images) panels.push_back(srgb(p));
      if (auto s = image::write_png(o.report / "fourier_panels.png",
                                    image::tile(panels, 2, 4, 1.0f), image::PngEncoding::raw);
          !s)
        return s.error();
    }
  }
  doc["convergence"] = conv;

  auto timing = time_layouts(ctx, o.scene, o.width_px, o.height_px, o.vergence_D,
                             o.timing_iterations, o.timing_runs);
  if (!timing) return timing.error();
  doc["timing"] = timing.value();

  if (!o.report.empty()) {
    std::vector<double> its;
    for (int i = 1; i <= o.iterations; ++i) its.push_back(i);
    auto series = [&](bool psnr) {
      std::vector<image::PlotSeries> s;
      for (const Schedule& schedule : schedules) {
        const Convergence& c = curves[schedule.key];
        s.push_back({schedule.label, its, psnr ? c.psnr : c.ssim, palette[s.size() % 4]});
      }
      s.back().color = {0.2f, 0.2f, 0.2f};
      const double f = conv["fourier"][psnr ? "psnr" : "ssim"].get<double>();
      s.push_back({"fourier", {1.0, double(o.iterations)}, {f, f}, palette[2], true});
      const double r = conv["fourier_refined"][psnr ? "psnr" : "ssim"].get<double>();
      s.push_back(
          {"fourier + 1 weighted SART", {1.0, double(o.iterations)}, {r, r}, palette[3], true});
      return s;
    };
    image::PlotOptions po;
    po.x_label = "iterations";
    po.title = "PSNR (dB)";
    po.x_min = 1;
    const auto p1 = image::plot_lines(series(true), po);
    po.title = "SSIM";
    const auto p2 = image::plot_lines(series(false), po);
    if (auto s = write_plot(o.report / "fig10_convergence.png", {p1, p2}); !s) return s.error();
    std::string md = "# Layered-display decomposition (Fig. 10, Table 2)\n\n";
    md += "Scene `" + o.scene.string() + "`, " + std::to_string(o.width_px) + "x" +
          std::to_string(o.height_px) + ", " + display::layout_name(layout) + " centred at " +
          fixed(layout.center_D, 2) + " D (vergence " + fixed(o.vergence_D, 2) +
          " D + tracker error " + fixed(o.tracker_error_D, 2) +
          " D), device: " + ctx.device_name() + ".\n\n";
    md += "![convergence](fig10_convergence.png)\n\nPSNR (dB) / SSIM:\n\n| iterations |";
    for (const Schedule& schedule : schedules) md += std::string(" ") + schedule.label + " |";
    md += "\n|---|---|---|---|\n";
    for (int k : {1, 2, 3, 4, 6, 10, 50, o.iterations})
      if (k <= o.iterations) {
        md += "| " + std::to_string(k) + " |";
        for (const Schedule& schedule : schedules)
          md += " " + fixed(curves[schedule.key].psnr[size_t(k - 1)], 2) + " / " +
                fixed(curves[schedule.key].ssim[size_t(k - 1)], 4) + " |";
        md += "\n";
      }
    for (const char* key : {"fourier", "fourier_refined"})
      md += std::string("\n") + key + ": PSNR " + fixed(conv[key]["psnr"].get<double>(), 2) +
            " dB, SSIM " + fixed(conv[key]["ssim"].get<double>(), 4) + ", " +
            fixed(conv[key]["ms"].get<double>(), 1) + " ms (" +
            conv[key]["where"].get<std::string>() + ").\n";
    md += "\n";
    md +=
        "| layout | images | SART precompute | SART iteration | weighted precompute | weighted "
        "iteration | fourier (CPU) |\n|---|---|---|---|---|---|---|\n";
    for (const auto& t : timing.value())
      md += "| " + t["layout"].get<std::string>() + " | " +
            std::to_string(t["focal_images"].get<int>()) + " | " +
            fixed(t["sart"]["precompute_ms"].get<double>(), 2) + " ms | " +
            fixed(t["sart"]["iteration_ms"].get<double>(), 2) + " ms | " +
            fixed(t["weighted"]["precompute_ms"].get<double>(), 2) + " ms | " +
            fixed(t["weighted"]["iteration_ms"].get<double>(), 2) + " ms | " +
            fixed(t["fourier"]["ms"].get<double>(), 1) + " ms |\n";
    if (auto s = core::write_text_file_atomically(o.report / "report.md", md); !s) return s.error();
  }
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  return text;
}

// ---------------------------------------------------------------------------------------------
// eval display

namespace {
// A vertical sinusoidal grating, one row (convolution repeats edge rows, so one row stands for
// an image of any height): mean 0.5, contrast 1, `cpd` cycles per degree.
image::Image grating(int width, double cpd, double px_per_deg) {
  image::Image g(width, 1, 3);
  for (int x = 0; x < width; ++x) {
    const float v = float(0.5 + 0.5 * std::sin(2 * std::numbers::pi * cpd * x / px_per_deg));
    for (int c = 0; c < 3; ++c) g.at(x, 0, c) = v;
  }
  return g;
}

// Contrast of the `cpd` component of the middle of a row: amplitude / mean over a whole number
// of periods (the grating's own contrast is 1).
double contrast(const image::Image& row, double cpd, double px_per_deg, int window) {
  const int start = (row.width - window) / 2;
  double s = 0, c = 0, mean = 0;
  for (int x = start; x < start + window; ++x) {
    const double phase = 2 * std::numbers::pi * cpd * x / px_per_deg;
    const double v = row.at(x, 0, 1);
    s += v * std::sin(phase), c += v * std::cos(phase), mean += v;
  }
  mean /= window;
  return mean > 0 ? 2.0 * std::hypot(s, c) / window / mean : 0.0;
}

struct ContrastResult {
  std::vector<double> cpd, offsets;
  std::map<std::string, std::vector<std::vector<double>>> contrast;  // [offset][cpd]
};

core::Result<ContrastResult> contrast_curves(gpu::Context& ctx, const DisplayEvalOptions& o) {
  // 10 degrees wide, at grating_px_per_deg: the vertical field of one pixel row is 1 / px_per_deg.
  const int width = int(std::lround(10 * o.grating_px_per_deg));
  const int window = int(std::lround(5 * o.grating_px_per_deg));  // 5 deg: whole periods
  ContrastResult r;
  for (int c = 1; c <= o.max_cpd; ++c) r.cpd.push_back(c);
  const int steps = int(std::lround(0.6 / o.offset_step_D));
  for (int k = -steps; k <= steps; ++k) r.offsets.push_back(0.6 * k / steps);
  std::vector<image::Image> gratings;
  for (double cpd : r.cpd) gratings.push_back(grating(width, cpd, o.grating_px_per_deg));
  for (Layout l : paper_layouts(width, 1, true)) {
    l.fov_y_deg = 1.0 / o.grating_px_per_deg;
    l.fov_x_deg = 10.0;
    l.iterations = o.grating_iterations;
    l.weighted_iterations = l.iterations;  // the paper's weighted SART
    const std::string name = display::layout_name(l);
    core::log_info("eval display: contrast, " + name);
    auto d = display::Decomposer::create(ctx, display::centred_at(l, o.vergence_D));
    if (!d) return make_error(name + ": " + d.error().message);
    const optics::LensModel eye = display::eye_model(l);
    for (double offset : r.offsets) {
      d.value()->set_center(o.vergence_D + offset);
      const Layout& placed = d.value()->layout();
      std::vector<double> row;
      for (size_t c = 0; c < r.cpd.size(); ++c) {
        // What the eye would see of the real grating at the vergence distance, focused at f_i.
        const image::Image& g = gratings[c];
        image::FocalStack target;
        for (double f : display::stack_focus_D(placed)) {
          image::Image blurred(width, 1, 3);
          optics::convolve_add(g.pixels, {width, 1, 3}, optics::eye_psf(eye, f, o.vergence_D), 1.0f,
                               blurred.pixels);
          target.images.push_back(std::move(blurred));
          target.focus_D.push_back(f);
        }
        auto panels = d.value()->decompose(target);
        if (!panels) return make_error(name + ": " + panels.error().message);
        const image::Image seen = display::perceive(panels.value(), placed, o.vergence_D);
        row.push_back(contrast(seen, r.cpd[c], o.grating_px_per_deg, window));
      }
      r.contrast[name].push_back(row);
    }
  }
  return r;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}
}  // namespace

core::Result<std::string> eval_display(gpu::Context& ctx, const DisplayEvalOptions& o) {
  if (o.scenes.empty()) return make_error("eval display: no scenes given");
  if (o.max_cpd < 1 || o.max_cpd > 60) return make_error("eval display: max_cpd must lie in 1..60");
  if (!(o.offset_step_D >= 0.01 && o.offset_step_D <= 0.6))
    return make_error("eval display: the offset step must lie in 0.01..0.6 D");
  if (auto s = ensure_folder(o.report); !s) return s.error();
  ordered_json doc = {{"eval", "display"},
                      {"device", ctx.device_name()},
                      {"vergence_D", o.vergence_D},
                      {"solver", "weighted_sart"},
                      {"iterations", o.iterations},
                      {"grating_iterations", o.grating_iterations},
                      {"pupil_mm", Layout{}.pupil_mm}};

  // Part 1: perceived contrast of gratings against the offset of the volume from the vergence.
  auto contrast = contrast_curves(ctx, o);
  if (!contrast) return contrast.error();
  const ContrastResult& cr = contrast.value();
  std::vector<double> errors;  // |offset| values 0..0.6
  for (double off : cr.offsets)
    if (off >= -1e-9) errors.push_back(off);
  ordered_json layouts;
  std::map<std::string, std::vector<double>> by_offset, by_error;
  for (const auto& [name, table] : cr.contrast) {
    std::vector<double> mean_per_offset;
    for (const auto& row : table) mean_per_offset.push_back(mean_of(row));
    // Mean over a tracker error uniformly within +-e (the offsets from -e to e).
    std::vector<double> over_error, signed_mean;
    for (double e : errors) {
      std::vector<double> within;
      for (size_t k = 0; k < cr.offsets.size(); ++k)
        if (std::abs(cr.offsets[k]) <= e + 1e-9) within.push_back(mean_per_offset[k]);
      over_error.push_back(mean_of(within));
      // Offsets of either sign, averaged, for the curve against |offset|.
      std::vector<double> both;
      for (size_t k = 0; k < cr.offsets.size(); ++k)
        if (std::abs(std::abs(cr.offsets[k]) - e) < 1e-9) both.push_back(mean_per_offset[k]);
      signed_mean.push_back(mean_of(both));
    }
    by_offset[name] = signed_mean;
    by_error[name] = over_error;
    layouts[name] = {{"mean_contrast", mean_per_offset},
                     {"contrast", table},
                     {"mean_contrast_by_abs_offset", signed_mean},
                     {"mean_contrast_over_error", over_error}};
  }
  doc["contrast"] = {{"cpd", cr.cpd},
                     {"offsets_D", cr.offsets},
                     {"errors_D", errors},
                     {"px_per_deg", o.grating_px_per_deg},
                     {"layouts", layouts}};

  // Part 2: image quality against tracker error on real scenes.
  auto renderers = make_renderers(ctx);
  if (!renderers) return renderers.error();
  std::vector<double> grid;  // every distance any layout and error needs: vergence + k 0.1 D
  for (int k = -12; k <= 12; ++k) grid.push_back(o.vergence_D + 0.1 * k);
  std::reverse(grid.begin(), grid.end());  // near first
  const std::vector<double> quality_errors = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  ordered_json quality = ordered_json::array();
  std::vector<image::Image> quality_plots;
  for (const fs::path& scene_path : o.scenes) {
    core::log_info("eval display: rendering " + scene_path.string() + " at " +
                   std::to_string(grid.size()) + " focus distances");
    auto stack = scene_stack(renderers.value(), scene_path, grid, o.width_px, o.height_px);
    if (!stack) return stack.error();
    const image::Image truth = srgb(stack.value().images[12]);  // focused at the vergence
    ordered_json per_layout;
    std::vector<image::PlotSeries> series;
    for (Layout l : paper_layouts(o.width_px, o.height_px, true)) {
      l.iterations = o.iterations;
      l.weighted_iterations = l.iterations;
      const std::string name = display::layout_name(l);
      auto d = display::Decomposer::create(ctx, display::centred_at(l, o.vergence_D));
      if (!d) return d.error();
      std::vector<double> psnr, ssim;
      for (double e : quality_errors) {
        Quality q;
        for (double sign : {1.0, -1.0}) {
          d.value()->set_center(o.vergence_D + sign * e);
          image::FocalStack target;
          for (double f : display::stack_focus_D(d.value()->layout())) {
            const auto nearest = std::min_element(
                grid.begin(), grid.end(),
                [&](double a, double b) { return std::abs(a - f) < std::abs(b - f); });
            target.images.push_back(stack.value().images[size_t(nearest - grid.begin())]);
            target.focus_D.push_back(f);
          }
          auto panels = d.value()->decompose(target);
          if (!panels) return panels.error();
          const image::Image seen =
              srgb(display::perceive(panels.value(), d.value()->layout(), o.vergence_D));
          q.psnr += 0.5 * image::psnr(seen, truth, 1.0);
          q.ssim += 0.5 * image::ssim(seen, truth, 1.0);
        }
        psnr.push_back(q.psnr);
        ssim.push_back(q.ssim);
        core::log_info("eval display: " + scene_path.stem().string() + " " + name + " error " +
                       fixed(e, 1) + " D: PSNR " + fixed(q.psnr, 2) + " dB, SSIM " +
                       fixed(q.ssim, 4));
      }
      per_layout[name] = {{"psnr", psnr}, {"ssim", ssim}};
      series.push_back({name, quality_errors, psnr, palette[series.size() % 4]});
    }
    quality.push_back(
        {{"scene", scene_path.string()}, {"errors_D", quality_errors}, {"layouts", per_layout}});
    image::PlotOptions po;
    po.title = scene_path.stem().string() + ": PSNR (dB)";
    po.x_label = "eye-tracker error (D)";
    quality_plots.push_back(image::plot_lines(series, po));
  }
  doc["quality"] = quality;

  if (!o.report.empty()) {
    auto curves = [&](const std::map<std::string, std::vector<double>>& data) {
      std::vector<image::PlotSeries> s;
      for (const Layout& l : paper_layouts(1, 1, true)) {
        const std::string name = display::layout_name(l);
        s.push_back({name, errors, data.at(name), palette[s.size() % 4], false, true});
      }
      return s;
    };
    image::PlotOptions po;
    po.y_min = 0;
    po.y_max = 1;
    po.title = "mean contrast vs vergence offset";
    po.x_label = "offset of the volume from the vergence (D)";
    const auto p1 = image::plot_lines(curves(by_offset), po);
    po.title = "mean contrast over tracker error +-e";
    po.x_label = "tracker error e (D)";
    const auto p2 = image::plot_lines(curves(by_error), po);
    if (auto s = write_plot(o.report / "fig11_contrast.png", {p1, p2}); !s) return s.error();
    if (auto s = write_plot(o.report / "fig11_quality.png", quality_plots); !s) return s.error();
    std::string md = "# Perceived contrast and quality against eye-tracking error (Fig. 11)\n\n";
    md += "Eye: " + fixed(Layout{}.pupil_mm, 1) + " mm pupil, focused at the vergence " +
          fixed(o.vergence_D, 2) + " D; weighted SART, " + std::to_string(o.grating_iterations) +
          " iterations on the gratings, " + std::to_string(o.iterations) +
          " on the scenes; device: " + ctx.device_name() +
          ".\n\n![contrast](fig11_contrast.png)\n\n";
    md += "| offset (D) |";
    for (const Layout& l : paper_layouts(1, 1, true)) md += " " + display::layout_name(l) + " |";
    md += "\n|---|---|---|---|---|\n";
    for (size_t k = 0; k < errors.size(); ++k) {
      md += "| " + fixed(errors[k], 2) + " |";
      for (const Layout& l : paper_layouts(1, 1, true))
        md += " " + fixed(by_offset[display::layout_name(l)][k], 3) + " |";
      md += "\n";
    }
    md += "\n![quality](fig11_quality.png)\n";
    if (auto s = core::write_text_file_atomically(o.report / "report.md", md); !s) return s.error();
  }
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  return text;
}

}  // namespace mrfs::eval
