#include "runtime/eval/motion_eval.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/image/metrics.h"
#include "engine/image/plot.h"
#include "engine/image/png_io.h"
#include "runtime/motion/opencv_flow.h"
#include "runtime/eval/report_support.h"
#include "runtime/rig/synthetic_capture.h"

namespace mrfs::eval {

namespace fs = std::filesystem;
using core::make_error;
using json = nlohmann::ordered_json;
using motion::FlowMethod;

namespace {

struct Scores {
  std::vector<double> psnr, ssim;
  void add(const image::Image& a, const image::Image& b) {
    const image::Image sa = srgb(image::to_rgb(a)), sb = srgb(image::to_rgb(b));
    psnr.push_back(std::min(image::psnr(sa, sb, 1.0), 100.0));
    ssim.push_back(image::ssim(sa, sb, 1.0));
  }
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

double stddev(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() < 2 ? 0 : std::sqrt(s / double(v.size()));
}

json scores_json(const Scores& s) {
  return {{"psnr_mean", round_to(mean(s.psnr), 3)},
          {"psnr_std", round_to(stddev(s.psnr), 3)},
          {"ssim_mean", round_to(mean(s.ssim), 4)},
          {"ssim_std", round_to(stddev(s.ssim), 4)}};
}

rig::LensSchedule schedule_for(int focal_images, double interval_D, double nearest_D) {
  rig::LensSchedule s;
  for (int i = 0; i < focal_images; ++i) s.focus_D.push_back(nearest_D - interval_D * i);
  return s;  // 30 Hz, 10 ms exposures, t_r = trigger phase = 4 ms: the paper's rig
}

struct Video {
  std::vector<image::Image> frames;
  std::vector<rig::GroundTruth> truth;
};

core::Result<Video> film(gpu::Context& ctx, const fs::path& scene, const rig::LensSchedule& s,
                         const MotionEvalOptions& o) {
  rig::SyntheticOptions so;
  so.schedule = s;
  so.width = o.width;
  so.height = o.height;
  so.accum_grid = o.accum_grid;
  auto source = rig::SyntheticCapture::create(ctx, scene, so);
  if (!source) return source.error();
  if (auto st = source.value()->start(); !st) return st.error();
  Video v;
  const size_t frames = size_t(o.stacks) * s.stack_size();
  for (size_t k = 0; k < frames; ++k) {
    auto f = source.value()->next_frame(std::chrono::milliseconds(0));
    if (!f) return f.error();
    v.frames.push_back(std::move(f.value()->image));
    if (auto t = source.value()->take_ground_truth()) v.truth.push_back(std::move(*t));
  }
  return v;
}

// Runs one method over a video; scores each stack's compensated images at its last frame.
core::Result<Scores> score(motion::MotionKernels& kernels, FlowMethod method,
                           const motion::PatchMatchOptions& patchmatch, const Video& v,
                           const rig::LensSchedule& s, motion::MotionTimings* last_timings) {
  motion::CompensatorOptions co;
  co.method = method;
  co.patchmatch = patchmatch;
  auto comp = motion::MotionCompensator::create(&kernels, s.stack_size(), co);
  if (!comp) return comp.error();
  Scores scores;
  size_t truth = 0;
  for (size_t k = 0; k < v.frames.size(); ++k) {
    const size_t focus = rig::focus_index(s, k);
    auto r = comp.value()->push(v.frames[k], focus, s.focus_D[focus]);
    if (!r) return r.error();
    if ((k + 1) % s.stack_size() != 0 || !r.value()) continue;
    const rig::GroundTruth& gt = v.truth[truth++];
    // The current image is the ground truth's instant itself: only the others are scored.
    for (size_t j = 0; j < s.stack_size(); ++j)
      if (r.value()->age[j] > 0) scores.add(r.value()->stack.images[j], gt.images.images[j]);
    if (last_timings) *last_timings = r.value()->timings;
  }
  return scores;
}

// --- The real-data check: the keyboard sweep with a synthetic camera shake per frame. ---

// The content moves by t, turns by rotation_deg and grows by scale about the image centre:
// out(p) = src(A^-1 (p - c - t) + c).
image::Image affine_warp(const image::Image& src, double tx, double ty, double rotation_deg,
                         double scale) {
  const double c = std::cos(rotation_deg * M_PI / 180) / scale;
  const double sn = std::sin(rotation_deg * M_PI / 180) / scale;
  const double cx = src.width / 2.0, cy = src.height / 2.0;
  return motion::warp_affine(src, {c, sn, cx - c * (cx + tx) - sn * (cy + ty), -sn, c,
                                   cy + sn * (cx + tx) - c * (cy + ty)});
}

core::Result<std::vector<image::Image>> load_sweep(const fs::path& folder, int width, int height) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (e.path().extension() == ".png" || e.path().extension() == ".jpg") files.push_back(e.path());
  if (ec || files.size() < 2)
    return make_error(folder.string() + ": needs a focal sweep of images");
  std::sort(files.begin(), files.end());
  std::vector<image::Image> out;
  for (const auto& f : files) {
    auto img = image::read_png(f, image::PngEncoding::srgb);
    if (!img) return img.error();
    out.push_back(image::resize_cover_rgb(img.value(), width, height));
  }
  return out;
}

// The shake of frame k (k = current has none): a few pixels, a fraction of a degree, <1 %.
struct Shake {
  double tx, ty, rotation_deg, scale;
};
Shake shake_of(int k) {
  return {2.5 * std::sin(1.7 * k + 0.3), 1.8 * std::cos(1.3 * k), 0.5 * std::sin(2.1 * k),
          1.0 + 0.008 * std::cos(0.9 * k)};
}

core::Result<json> keyboard_check(motion::MotionKernels& kernels, const MotionEvalOptions& o) {
  auto sweep = load_sweep(o.keyboard, o.width, o.height);
  if (!sweep) return sweep.error();
  // Five images across the sweep, captured in order; the last is the current (unshaken) one.
  const size_t n = sweep.value().size();
  const std::vector<size_t> picks = {0, n / 4, n / 2, 3 * n / 4, n - 1};
  // The sweep breathes (its magnification changes with focus by a few per cent, more than the
  // shake), and a compensator rightly undoes that too. So the unshaken images are the sweep's
  // aligned onto the current one by a global affine map: what perfect compensation gives.
  std::vector<image::Image> clean;
  json breathing = json::array();
  for (size_t pick : picks) {
    if (pick == picks.back()) {  // the current image is its own geometry
      clean.push_back(sweep.value()[pick]);
      breathing.push_back(1.0);
      continue;
    }
    auto a = motion::register_affine(sweep.value()[pick], sweep.value()[picks.back()]);
    if (!a) return make_error(o.keyboard.string() + ": " + a.error().message);
    clean.push_back(motion::warp_affine(sweep.value()[pick], a.value()));
    breathing.push_back(round_to(
        std::sqrt(std::abs(a.value()[0] * a.value()[4] - a.value()[1] * a.value()[3])), 4));
  }
  json methods = json::object();
  std::map<std::string, Scores> scores;
  for (FlowMethod m : o.methods) {
    motion::CompensatorOptions co;
    co.method = m;
    co.patchmatch = o.patchmatch;
    auto comp = motion::MotionCompensator::create(&kernels, picks.size(), co);
    if (!comp) return comp.error();
    std::optional<motion::CompensatedStack> last;
    for (size_t k = 0; k < picks.size(); ++k) {
      const Shake sh = shake_of(int(k));
      const image::Image frame =
          k + 1 == picks.size() ? clean[k]
                                : affine_warp(clean[k], sh.tx, sh.ty, sh.rotation_deg, sh.scale);
      auto r = comp.value()->push(frame, k, double(k));
      if (!r) return r.error();
      if (r.value()) last = std::move(r.value());
    }
    if (!last) return make_error("keyboard check: no stack");
    Scores s;
    for (size_t k = 0; k + 1 < picks.size(); ++k) s.add(last->stack.images[k], clean[k]);
    json entry = scores_json(s);
    entry["per_image"] = json::array();
    for (size_t k = 0; k < s.psnr.size(); ++k)
      entry["per_image"].push_back(
          {{"psnr", round_to(s.psnr[k], 3)}, {"ssim", round_to(s.ssim[k], 4)}});
    methods[motion::flow_method_name(m)] = entry;
    scores[motion::flow_method_name(m)] = std::move(s);
  }
  // The test: every shaken image comes closer on both metrics than without compensation.
  if (scores.count("none"))
    for (const auto& [name, s] : scores) {
      if (name == "none") continue;
      const Scores& none = scores.at("none");
      bool closer = true;
      for (size_t k = 0; k < s.psnr.size(); ++k)
        closer = closer && s.psnr[k] > none.psnr[k] && s.ssim[k] > none.ssim[k];
      methods[name]["every_image_closer"] = closer;
    }
  return json{{"images", picks.size()},
              {"width", o.width},
              {"height", o.height},
              {"breathing_scale", breathing},
              {"methods", methods}};
}

// Images to time on at w x h: the sweep, or a pattern when there is none.
std::vector<image::Image> timing_images(const fs::path& keyboard, int w, int h) {
  std::vector<image::Image> base;
  if (!keyboard.empty())
    if (auto s = load_sweep(keyboard, w, h)) base = std::move(s.value());
  if (base.empty()) {
    image::Image p(w, h, 3);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c)
          p.at(x, y, c) =
              0.5f + 0.5f * std::sin(0.21f * x * (c + 1) + 0.13f * y + std::sin(0.05f * x * y));
    base.push_back(p);
  }
  return base;
}

// Two stacks of F frames, panning 1.5 px per frame. The image at focus j is the one that far
// across the sweep (a stack spans the sweep's range whatever its F, as a real one spans the
// lens's), so that every F times the same kind of content.
std::vector<image::Image> timing_frames(const std::vector<image::Image>& base, int F) {
  const rig::LensSchedule s = schedule_for(F, 0.3, 4.0);
  std::vector<image::Image> out;
  for (size_t k = 0; k < size_t(2 * F); ++k) {
    const size_t j = rig::focus_index(s, k);
    const size_t pick = (base.size() - 1) * j / size_t(F - 1);
    out.push_back(affine_warp(base[pick], 1.5 * double(k), 0.5 * double(k), 0, 1));
  }
  return out;
}

// GPU (or CPU, for OpenCV) milliseconds per stack: the F frames of the second stack.
core::Result<motion::MotionTimings> time_stack(motion::MotionKernels& kernels, FlowMethod method,
                                               const motion::PatchMatchOptions& patchmatch,
                                               const std::vector<image::Image>& frames, int F) {
  motion::CompensatorOptions co;
  co.method = method;
  co.patchmatch = patchmatch;
  auto comp = motion::MotionCompensator::create(&kernels, size_t(F), co);
  if (!comp) return comp.error();
  rig::LensSchedule s = schedule_for(F, 0.3, 4.0);
  motion::MotionTimings sum;
  for (size_t k = 0; k < frames.size(); ++k) {
    const size_t focus = rig::focus_index(s, k);
    auto r = comp.value()->push(frames[k], focus, s.focus_D[focus]);
    if (!r) return r.error();
    if (k >= size_t(F) && r.value()) {
      sum.flow_ms += r.value()->timings.flow_ms;
      sum.concat_ms += r.value()->timings.concat_ms;
      sum.remap_ms += r.value()->timings.remap_ms;
      sum.flows += r.value()->timings.flows;
      sum.concatenations += r.value()->timings.concatenations;
    }
  }
  return sum;
}

json patchmatch_json(const motion::PatchMatchOptions& p) {
  return {{"patch_size", p.patch_size},
          {"patch_stride", p.patch_stride},
          {"sparse_min_width", p.sparse_min_width},
          {"jump_steps", p.jump_steps},
          {"search_radius", p.search_radius},
          {"max_levels", p.max_levels},
          {"refine_steps", p.refine_steps},
          {"refine_radius", p.refine_radius},
          {"subpixel", p.subpixel}};
}

json timing_json(const motion::MotionTimings& t) {
  return {{"flow_ms", round_to(t.flow_ms, 2)},
          {"concat_ms", round_to(t.concat_ms, 2)},
          {"remap_ms", round_to(t.remap_ms, 2)},
          {"total_ms", round_to(t.flow_ms + t.concat_ms + t.remap_ms, 2)},
          {"flows", t.flows},
          {"concatenations", t.concatenations}};
}

const std::array<float, 3> method_colors[4] = {
    {0.5f, 0.5f, 0.5f}, {0.85f, 0.2f, 0.1f}, {0.1f, 0.4f, 0.85f}, {0.2f, 0.65f, 0.3f}};

// A y range with the upper third of the plot left to the legend and a margin below the lowest
// line (unless the bottom is set already).
void leave_room_for_legend(const std::vector<image::PlotSeries>& series, image::PlotOptions& po) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& s : series)
    for (double y : s.y) {
      lo = std::min(lo, y);
      hi = std::max(hi, y);
    }
  if (!(hi > lo)) return;
  po.y_max = hi + 0.5 * (hi - lo);
  if (!po.y_min) po.y_min = lo - 0.05 * (hi - lo);
}

core::Status write_plots(const json& doc, const MotionEvalOptions& o) {
  // Fig. 8: quality against the interval, every method, averaged over scenes and stack sizes.
  for (const char* metric : {"psnr_mean", "ssim_mean"}) {
    std::vector<image::PlotSeries> series;
    for (size_t mi = 0; mi < o.methods.size(); ++mi) {
      image::PlotSeries s{motion::flow_method_name(o.methods[mi]), {}, {}, method_colors[mi % 4]};
      s.markers = true;
      for (double interval : o.intervals_D) {
        std::vector<double> v;
        for (const auto& c : doc["conditions"])
          if (std::abs(c["interval_D"].get<double>() - interval) < 1e-9)
            v.push_back(c[motion::flow_method_name(o.methods[mi])][metric].get<double>());
        s.x.push_back(interval);
        s.y.push_back(mean(v));
      }
      series.push_back(s);
    }
    image::PlotOptions po;
    po.title =
        std::string("Fig. 8: ") + (metric[0] == 'p' ? "PSNR" : "SSIM") + " against the interval";
    po.width_px = 760;
    po.x_label = "interval (D)";
    po.y_label = metric[0] == 'p' ? "PSNR (dB)" : "SSIM";
    leave_room_for_legend(series, po);
    const std::string name = std::string("fig8_") + (metric[0] == 'p' ? "psnr" : "ssim") + ".png";
    if (auto s = image::write_png(o.report / name, image::plot_lines(series, po),
                                  image::PngEncoding::raw);
        !s)
      return s;
  }
  // Time per stack against focal images, one line per resolution (PatchMatch).
  std::vector<image::PlotSeries> series;
  int i = 0;
  for (const auto& [w, h] : o.timing_sizes) {
    image::PlotSeries s{
        std::to_string(w) + "x" + std::to_string(h), {}, {}, method_colors[i++ % 4]};
    s.markers = true;
    for (const auto& t : doc["timing"])
      // Without PatchMatch among the methods there is no PatchMatch time to plot (a const
      // json's operator[] must not be asked for a key it lacks).
      if (t["width"] == w && t["height"] == h && t.contains("patchmatch")) {
        s.x.push_back(t["focal_images"].get<double>());
        s.y.push_back(t["patchmatch"]["total_ms"].get<double>());
      }
    series.push_back(s);
  }
  image::PlotOptions po;
  po.title = "PatchMatch: GPU time per stack";
  po.width_px = 760;
  po.x_label = "focal images";
  po.y_label = "ms per stack";
  po.y_min = 0;
  leave_room_for_legend(series, po);
  return image::write_png(o.report / "fig8_timing.png", image::plot_lines(series, po),
                          image::PngEncoding::raw);
}

std::string report_markdown(const json& doc, const MotionEvalOptions& o) {
  std::string md =
      "# Motion compensation (Fig. 8)\n\nPSNR / SSIM (sRGB) of each compensated focal "
      "image (all but the current one, which is the ground truth's instant) against "
      "the ground truth, mean over the stacks of each condition.\n\n"
      "| scene | F | interval D |";
  for (FlowMethod m : o.methods) md += std::string(" ") + motion::flow_method_name(m) + " |";
  md += "\n|---|---|---|";
  for (size_t i = 0; i < o.methods.size(); ++i) md += "---|";
  md += "\n";
  for (const auto& c : doc["conditions"]) {
    md += "| " + c["scene"].get<std::string>() + " | " +
          std::to_string(c["focal_images"].get<int>()) + " | " +
          fixed(c["interval_D"].get<double>(), 1) + " |";
    for (FlowMethod m : o.methods) {
      const auto& s = c[motion::flow_method_name(m)];
      md += " " + fixed(s["psnr_mean"].get<double>(), 2) + " / " +
            fixed(s["ssim_mean"].get<double>(), 4) + " |";
    }
    md += "\n";
  }
  if (doc.contains("keyboard_shake")) {
    const auto& k = doc["keyboard_shake"];
    md += "\n## Real data: the keyboard sweep, shaken per frame\n\n" +
          std::to_string(k["images"].get<int>()) + " images across the sweep at " +
          std::to_string(k["width"].get<int>()) + "x" + std::to_string(k["height"].get<int>()) +
          ", the last one current and unshaken; each compensated image against its unshaken "
          "one (aligned for the sweep's focus breathing, scales " +
          k["breathing_scale"].dump() +
          "). PSNR / SSIM per image, oldest first.\n\n"
          "| method | mean | per image | every image closer |\n|---|---|---|---|\n";
    for (const auto& [name, e] : k["methods"].items()) {
      md += "| " + name + " | " + fixed(e["psnr_mean"].get<double>(), 2) + " / " +
            fixed(e["ssim_mean"].get<double>(), 4) + " |";
      for (const auto& i : e["per_image"])
        md += " " + fixed(i["psnr"].get<double>(), 2) + " / " + fixed(i["ssim"].get<double>(), 3);
      md += std::string(" | ") +
            (e.contains("every_image_closer") ? (e["every_image_closer"].get<bool>() ? "yes" : "no")
                                              : "") +
            " |\n";
    }
  }
  md += "\nPlots: `fig8_psnr.png`, `fig8_ssim.png`, `fig8_timing.png`.\n";
  return md;
}

}  // namespace

core::Result<std::string> eval_motion(gpu::Context& ctx, const MotionEvalOptions& o) {
  if (o.scenes.empty()) return make_error("eval motion: no scenes");
  if (o.stacks < 1) return make_error("eval motion: --stacks must be at least 1");
  for (int f : o.focal_images)
    if (f < 2 || f > 16) return make_error("eval motion: focal images must be 2..16");
  if (auto s = ensure_folder(o.report); !s) return s.error();
  auto kernels = motion::MotionKernels::create(ctx);
  if (!kernels) return kernels.error();
  json conditions = json::array();
  const size_t total = o.scenes.size() * o.focal_images.size() * o.intervals_D.size();
  size_t done = 0;
  for (const fs::path& scene : o.scenes)
    for (int F : o.focal_images)
      for (double interval : o.intervals_D) {
        const rig::LensSchedule s = schedule_for(F, interval, o.nearest_D);
        if (s.focus_D.back() < 0)
          return make_error("eval motion: " + std::to_string(F) + " images " +
                            std::to_string(interval) + " D apart run past infinity from " +
                            std::to_string(o.nearest_D) + " D");
        auto video = film(ctx, scene, s, o);
        if (!video) return make_error(scene.string() + ": " + video.error().message);
        json c = {{"scene", scene.stem().string()}, {"focal_images", F}, {"interval_D", interval}};
        for (FlowMethod m : o.methods) {
          auto sc = score(*kernels.value(), m, o.patchmatch, video.value(), s, nullptr);
          if (!sc) return sc.error();
          c[motion::flow_method_name(m)] = scores_json(sc.value());
        }
        ++done;
        std::string line = "eval motion: " + std::to_string(done) + "/" + std::to_string(total) +
                           " " + scene.stem().string() + " F=" + std::to_string(F) + " interval " +
                           fixed(interval, 1) + " D:";
        for (FlowMethod m : o.methods)
          line += std::string(" ") + motion::flow_method_name(m) + " " +
                  fixed(c[motion::flow_method_name(m)]["psnr_mean"].get<double>(), 2) + " dB";
        core::log_info(line);
        conditions.push_back(std::move(c));
      }
  json timing = json::array();
  for (const auto& [w, h] : o.timing_sizes) {
    const std::vector<image::Image> images = timing_images(o.keyboard, w, h);
    for (int F : o.focal_images) {
      const auto frames = timing_frames(images, F);
      json t = {{"width", w}, {"height", h}, {"focal_images", F}};
      for (FlowMethod m : o.methods) {
        if (m == FlowMethod::none) continue;
        auto r = time_stack(*kernels.value(), m, o.patchmatch, frames, F);
        if (!r) return r.error();
        t[motion::flow_method_name(m)] = timing_json(r.value());
      }
      core::log_info("eval motion: timing " + std::to_string(w) + "x" + std::to_string(h) +
                     " F=" + std::to_string(F));
      timing.push_back(std::move(t));
    }
  }
  json doc = {{"eval", "motion"},
              {"device", ctx.device_name()},
              {"size", {{"width", o.width}, {"height", o.height}}},
              {"accum_grid", o.accum_grid},
              {"stacks_per_condition", o.stacks},
              {"patchmatch_options", patchmatch_json(o.patchmatch)},
              {"conditions", conditions},
              {"timing", timing}};
  if (!o.keyboard.empty()) {
    auto k = keyboard_check(*kernels.value(), o);
    if (!k) return k.error();
    doc["keyboard_shake"] = k.value();
  }
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  if (!o.report.empty()) {
    if (auto s = write_plots(doc, o); !s) return s.error();
    if (auto s = core::write_text_file_atomically(o.report / "report.md", report_markdown(doc, o));
        !s)
      return s.error();
  }
  return text;
}

core::Result<std::string> bench_motion(gpu::Context& ctx, const MotionBenchOptions& o) {
  auto kernels = motion::MotionKernels::create(ctx);
  if (!kernels) return kernels.error();
  json stacks = json::array();
  const std::vector<image::Image> images = timing_images(o.keyboard, o.width, o.height);
  for (int F : o.focal_images) {
    if (F < 2 || F > 16) return make_error("bench motion: focal images must be 2..16");
    const auto frames = timing_frames(images, F);
    auto t = time_stack(*kernels.value(), FlowMethod::patchmatch, o.patchmatch, frames, F);
    if (!t) return t.error();
    json entry = timing_json(t.value());
    entry["focal_images"] = F;
    core::log_info("bench motion: F=" + std::to_string(F) + " " +
                   fixed(t.value().flow_ms + t.value().concat_ms + t.value().remap_ms, 1) +
                   " ms per stack");
    stacks.push_back(entry);
  }
  // One flow between two frames of a stack (moved and refocused), level by level: where its
  // time goes.
  const auto pair = timing_frames(images, 2);
  auto flow = kernels.value()->patchmatch(pair[0], pair[1], o.patchmatch);
  if (!flow) return flow.error();
  json levels = json::array();
  for (const motion::PatchMatchLevelTiming& l : kernels.value()->last_levels())
    levels.push_back({{"width", l.width},
                      {"height", l.height},
                      {"passes", l.passes},
                      {"gpu_ms", round_to(l.gpu_ms, 2)},
                      {"ms_per_pass", round_to(l.gpu_ms / std::max(1, l.passes), 2)},
                      {"host_ms", round_to(l.host_ms, 2)}});
  json doc = {{"bench", "motion"},      {"device", ctx.device_name()},
              {"method", "patchmatch"}, {"patchmatch_options", patchmatch_json(o.patchmatch)},
              {"width", o.width},       {"height", o.height},
              {"stacks", stacks},       {"flow_levels", levels}};
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  return text;
}

}  // namespace mrfs::eval
