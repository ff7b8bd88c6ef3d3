#include "runtime/eval/mix_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/image/metrics.h"
#include "engine/image/png_io.h"
#include "engine/scene/scene_file.h"
#include "runtime/pipeline/mixing.h"
#include "runtime/pipeline/mr_stack.h"
#include "runtime/eval/render_eval.h"
#include "runtime/eval/report_support.h"

namespace mrfs::eval {
// The evaluations drive the product path's stages.
using namespace mrfs::pipeline;
namespace fs = std::filesystem;
using core::make_error;
using nlohmann::ordered_json;

namespace {
struct Method {
  const char* name;
  scene::RealDepthSource source;
  scene::MixMode mix;
};
const Method methods[] = {
    {"over", scene::RealDepthSource::phantom, scene::MixMode::over},
    {"phantom", scene::RealDepthSource::phantom, scene::MixMode::phantom},
    {"paper", scene::RealDepthSource::phantom, scene::MixMode::paper},
    {"paper_capture_depth", scene::RealDepthSource::capture, scene::MixMode::paper},
    {"focus", scene::RealDepthSource::focus, scene::MixMode::paper},
};

fs::path twin(const fs::path& scene, const char* suffix) {
  return scene.parent_path() / (scene.stem().string() + suffix + ".mrscene");
}

// Sets the scene's RealDepth (on the entity holding it, or a new one).
void set_real_depth(scene::Scene& s, scene::RealDepthSource source, scene::MixMode mix) {
  core::Entity holder = core::null_entity;
  s.registry.view<scene::RealDepth>().each([&](core::Entity e, scene::RealDepth&) {
    if (holder.is_null()) holder = e;
  });
  if (holder.is_null()) holder = s.registry.create();
  if (!s.registry.has<scene::RealDepth>(holder)) s.registry.emplace<scene::RealDepth>(holder);
  scene::RealDepth& r = s.registry.get<scene::RealDepth>(holder);
  r.source = source;
  r.mix = mix;
}

// The accumulation-buffer focal stack of a scene (its content as the real world), RGB.
core::Result<image::FocalStack> accumulated(Renderers& r, scene::Scene& s, scene::AssetCache& assets,
                                            const std::vector<double>& focus, int w, int h,
                                            int grid) {
  auto setup = render::focal_stack_setup(s, scene::Eye::left, focus, w, h);
  if (!setup) return setup.error();
  setup.value().settings.method = scene::FocalStackMethod::accum;
  setup.value().settings.accum_grid = grid;
  auto stack = r.focal->render(s, assets, scene::Eye::left, setup.value());
  if (!stack) return stack.error();
  image::FocalStack out;
  for (const image::Image& img : stack.value().stack.images) out.images.push_back(image::to_rgb(img));
  out.focus_D = focus;
  return out;
}

// The centre view's raster of a scene's content (no phantoms).
core::Result<render::RenderedView> centre_view(Renderers& r, scene::Scene& s,
                                               scene::AssetCache& assets, int w, int h) {
  const core::Entity cam = render::find_camera(s, scene::Eye::left);
  if (cam.is_null()) return make_error("no RigCamera for the left eye");
  auto view = render::camera_view(s, cam, w, h);
  if (!view) return view.error();
  return r.raster->render(s, assets, view.value(), nullptr, render::Draws::virtual_only);
}

// Pixels within `radius` of a virtual pixel that the real surface occludes.
struct Region {
  std::vector<uint8_t> mask;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // bounding box, exclusive ends
  size_t count = 0;
};
Region interaction_region(const render::RenderedView& virtual_view, const image::Image& real_D,
                          double tolerance_D, int radius) {
  const int w = real_D.width, h = real_D.height;
  const image::Image virtual_D = diopters_of(virtual_view.depth);
  std::vector<uint8_t> occluded(size_t(w) * h, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      occluded[size_t(y) * w + x] = virtual_view.color.at(x, y, 3) > 0 &&
                                    real_D.at(x, y, 0) > virtual_D.at(x, y, 0) + float(tolerance_D);
  Region r;
  r.mask.assign(size_t(w) * h, 0);
  r.x0 = w, r.y0 = h;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      bool near = false;
      for (int dy = -radius; dy <= radius && !near; ++dy)
        for (int dx = -radius; dx <= radius && !near; ++dx) {
          const int sx = x + dx, sy = y + dy;
          near = sx >= 0 && sy >= 0 && sx < w && sy < h && dx * dx + dy * dy <= radius * radius &&
                 occluded[size_t(sy) * w + sx];
        }
      if (!near) continue;
      r.mask[size_t(y) * w + x] = 1;
      ++r.count;
      r.x0 = std::min(r.x0, x), r.y0 = std::min(r.y0, y);
      r.x1 = std::max(r.x1, x + 1), r.y1 = std::max(r.y1, y + 1);
    }
  return r;
}

double masked_psnr(const image::Image& a, const image::Image& b, const Region& region) {
  double sum = 0;
  size_t n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      if (!region.mask[size_t(y) * a.width + x]) continue;
      for (int c = 0; c < 3; ++c) sum += std::pow(a.at(x, y, c) - b.at(x, y, c), 2);
      n += 3;
    }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  return sum == 0 ? 99.0 : 10.0 * std::log10(n / sum);
}

double box_ssim(const image::Image& a, const image::Image& b, const Region& region) {
  // SSIM needs room for its window: at least 11 px a side.
  const int pad = 6;
  const int x0 = std::max(0, region.x0 - pad), y0 = std::max(0, region.y0 - pad);
  const int x1 = std::min(a.width, region.x1 + pad), y1 = std::min(a.height, region.y1 + pad);
  if (region.count == 0 || x1 - x0 < 11 || y1 - y0 < 11)
    return std::numeric_limits<double>::quiet_NaN();
  return image::ssim(image::crop(a, x0, y0, x1 - x0, y1 - y0),
                     image::crop(b, x0, y0, x1 - x0, y1 - y0), 1.0);
}

ordered_json number(double v, int digits) {
  return std::isfinite(v) ? ordered_json(round_to(v, digits)) : ordered_json(nullptr);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size())))];
}

// Crops around the region's centre at the near and far focus: ground truth and each method.
image::Image crop_sheet(const std::vector<const image::FocalStack*>& stacks, const Region& region) {
  const image::Image& first = stacks[0]->images[0];
  const int cw = std::max(8, first.width / 3), ch = std::max(8, first.height / 3);
  const int cx = region.count ? (region.x0 + region.x1) / 2 : first.width / 2;
  const int cy = region.count ? (region.y0 + region.y1) / 2 : first.height / 2;
  const int x0 = std::clamp(cx - cw / 2, 0, first.width - cw);
  const int y0 = std::clamp(cy - ch / 2, 0, first.height - ch);
  std::vector<image::Image> cells;
  for (size_t row : {size_t(0), stacks[0]->size() - 1})
    for (const image::FocalStack* s : stacks)
      cells.push_back(image::resize_bilinear(image::crop(s->images[row], x0, y0, cw, ch), cw * 2,
                                             ch * 2));
  return image::tile(cells, int(stacks.size()), 4, 1.0f);
}
}  // namespace

core::Result<std::string> eval_mix(gpu::Context& ctx, const MixEvalOptions& o) {
  if (o.scenes.empty()) return make_error("eval mix: no scenes");
  if (o.focal_images < 2) return make_error("eval mix: needs at least two focal images");
  if (auto s = ensure_folder(o.report); !s) return s.error();
  auto made = make_renderers(ctx);
  if (!made) return made.error();
  Renderers& r = made.value();
  const std::vector<double> focus = focus_sweep(o.near_D, o.far_D, o.focal_images);
  const int w = o.width_px, h = o.height_px;
  ordered_json doc = {{"eval", "mix"},
                      {"device", ctx.device_name()},
                      {"size", std::to_string(w) + "x" + std::to_string(h)},
                      {"focus_D", focus},
                      {"accum_grid", o.accum_grid}};
  std::map<std::string, std::vector<double>> region_psnr;
  std::string table = "| scene | method | PSNR | SSIM | region PSNR | region SSIM |\n"
                      "|---|---|---|---|---|---|\n";
  for (const fs::path& path : o.scenes) {
    const std::string name = path.stem().string();
    auto mr = scene::load_scene(path);
    auto real = scene::load_scene(twin(path, "_real"));
    auto truth = scene::load_scene(twin(path, "_truth"));
    for (auto* loaded : {&mr, &real, &truth})
      if (!*loaded) return make_error(name + ": " + loaded->error().message);
    scene::AssetCache assets;
    core::log_info("eval mix: " + name + ": the capture (accumulation, " +
                   std::to_string(o.accum_grid) + "x" + std::to_string(o.accum_grid) + " grid)");
    auto captured = accumulated(r, real.value(), assets, focus, w, h, o.accum_grid);
    if (!captured) return make_error(name + "_real: " + captured.error().message);
    core::log_info("eval mix: " + name + ": the ground truth");
    auto gt = accumulated(r, truth.value(), assets, focus, w, h, o.accum_grid);
    if (!gt) return make_error(name + "_truth: " + gt.error().message);
    auto real_view = centre_view(r, real.value(), assets, w, h);
    auto virtual_view = centre_view(r, mr.value(), assets, w, h);
    if (!real_view || !virtual_view) return make_error(name + ": centre views failed");
    const image::Image& true_depth_m = real_view.value().depth;
    const image::Image true_depth_D = diopters_of(true_depth_m);

    auto setup = render::focal_stack_setup(mr.value(), scene::Eye::left, focus, w, h);
    if (!setup) return setup.error();
    // The largest CoC of the stack: the nearest MPI plane or infinity at the far focus.
    double widest_defocus = 0;
    for (double f : focus)
      widest_defocus = std::max({widest_defocus, f, double(setup.value().settings.mpi_near_D) - f});
    const int radius = int(std::ceil(render::coc_radius_px(setup.value().lens, 0.0, widest_defocus)));
    const Region region =
        interaction_region(virtual_view.value(), true_depth_D,
                           render::occlusion_tolerance_D(setup.value().settings), radius);
    ordered_json scene_json = {{"name", name},
                               {"region_fraction", round_to(double(region.count) / (w * h), 4)},
                               {"region_radius_px", radius}};
    std::vector<image::FocalStack> results;
    for (const Method& m : methods) {
      core::log_info(std::string("eval mix: ") + name + ": " + m.name);
      set_real_depth(mr.value(), m.source, m.mix);
      auto mixed = mix_mr_stack(r.passes(), mr.value(), assets, scene::Eye::left, captured.value(),
                                focus, w, h, &true_depth_m);
      if (!mixed) return make_error(name + ": " + m.name + ": " + mixed.error().message);
      ordered_json per_focus = ordered_json::array();
      double psnr_sum = 0, ssim_sum = 0, rpsnr_sum = 0, rssim_sum = 0;
      for (size_t i = 0; i < focus.size(); ++i) {
        const image::Image a = srgb(mixed.value().stack.images[i]), b = srgb(gt.value().images[i]);
        const double p = image::psnr(a, b, 1.0), s = image::ssim(a, b, 1.0);
        const double rp = masked_psnr(a, b, region), rs = box_ssim(a, b, region);
        psnr_sum += p, ssim_sum += s, rpsnr_sum += rp, rssim_sum += rs;
        per_focus.push_back({{"focus_D", round_to(focus[i], 3)},
                             {"psnr", number(p, 2)},
                             {"ssim", number(s, 4)},
                             {"psnr_region", number(rp, 2)},
                             {"ssim_region", number(rs, 4)}});
      }
      const double n = double(focus.size());
      ordered_json mj = {{"psnr", number(psnr_sum / n, 2)},
                         {"ssim", number(ssim_sum / n, 4)},
                         {"psnr_region", number(rpsnr_sum / n, 2)},
                         {"ssim_region", number(rssim_sum / n, 4)},
                         {"ms_real_depth", round_to(mixed.value().real.gpu_ms, 2)},
                         {"ms_mix", round_to(mixed.value().mix_gpu_ms, 2)},
                         {"per_focus", per_focus}};
      if (mixed.value().real.focus) {
        std::vector<double> errors;
        const image::Image& d = mixed.value().real.depth_D;
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w; ++x)
            errors.push_back(std::abs(d.at(x, y, 0) - true_depth_D.at(x, y, 0)));
        mj["depth_error_D"] = {{"median", round_to(percentile(errors, 0.5), 3)},
                               {"p90", round_to(percentile(errors, 0.9), 3)}};
        mj["confident_fraction"] = round_to(mixed.value().real.focus->confident_fraction(), 3);
      }
      if (mixed.value().real.focus && !o.report.empty()) {
        // True depth | depth from focus | its confidence: grey D / 5 (near bright), confidence.
        const render::DepthFromFocusResult& dff = *mixed.value().real.focus;
        image::Image truth_D(w, h, 1), estimate_D(w, h, 1);
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w; ++x) {
            truth_D.at(x, y, 0) = std::min(1.0f, true_depth_D.at(x, y, 0) / 5.0f);
            estimate_D.at(x, y, 0) = std::min(1.0f, mixed.value().real.depth_D.at(x, y, 0) / 5.0f);
          }
        const std::vector<image::Image> maps = {truth_D, estimate_D, dff.confidence};
        if (auto st = image::write_png(o.report / (name + "_depth.png"), image::tile(maps, 3, 4, 1.0f),
                                       image::PngEncoding::raw);
            !st)
          return st.error();
      }
      if (std::isfinite(rpsnr_sum)) region_psnr[m.name].push_back(rpsnr_sum / n);
      table += "| " + name + " | " + m.name + " | " + fixed(psnr_sum / n, 2) + " | " +
               fixed(ssim_sum / n, 4) + " | " + fixed(rpsnr_sum / n, 2) + " | " +
               fixed(rssim_sum / n, 4) + " |\n";
      scene_json["methods"][m.name] = mj;
      results.push_back(std::move(mixed.value().stack));
    }
    if (!o.report.empty()) {
      std::vector<const image::FocalStack*> shown = {&gt.value()};
      for (size_t k : {size_t(0), size_t(1), size_t(2), size_t(4)}) shown.push_back(&results[k]);
      const image::Image sheet = crop_sheet(shown, region);
      if (auto s = image::write_png(o.report / (name + "_crops.png"), sheet, image::PngEncoding::srgb); !s)
        return s.error();
    }
    doc["scenes"].push_back(scene_json);
  }
  for (const auto& [method, values] : region_psnr) {
    double sum = 0;
    for (double v : values) sum += v;
    doc["mean_psnr_region"][method] = round_to(sum / double(values.size()), 2);
  }
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  if (!o.report.empty()) {
    std::string md = "# Mixing rendered and captured focal stacks (paper section 5.2)\n\n"
                     "Against an accumulation-buffer ground truth of real and virtual content "
                     "together; sRGB, mean over " + std::to_string(o.focal_images) +
                     " focal images (" + fixed(o.near_D, 2) + "-" + fixed(o.far_D, 2) +
                     " D), " + std::to_string(w) + "x" + std::to_string(h) +
                     ". The region: pixels within the largest CoC of a virtual pixel the real "
                     "surface occludes.\n\n" + table +
                     "\nCrops (`<scene>_crops.png`): near focus (top), far focus (bottom); ground "
                     "truth, over, phantom, paper, focus, left to right. Depth (`<scene>_depth.png`): "
                     "the true depth, the depth from focus (grey = D / 5, near bright) and its "
                     "confidence.\n";
    if (auto s = core::write_text_file_atomically(o.report / "report.md", md); !s) return s.error();
  }
  return text;
}

core::Result<std::string> bench_mix(gpu::Context& ctx, const MixBenchOptions& o) {
  auto mr = scene::load_scene(o.scene);
  if (!mr) return mr.error();
  auto real = scene::load_scene(twin(o.scene, "_real"));
  if (!real) return make_error("bench mix needs the scene's _real twin: " + real.error().message);
  auto made = make_renderers(ctx);
  if (!made) return made.error();
  Renderers& r = made.value();
  scene::AssetCache assets;
  const std::vector<double> focus = focus_sweep(4.0, 0.67, o.focal_images);
  const int w = o.width_px, h = o.height_px;
  // The capture: the real scene's focal stack (five views: timing only needs its content).
  auto real_stack = r.focal->render(real.value(), assets, scene::Eye::left, focus, w, h);
  if (!real_stack) return real_stack.error();
  image::FocalStack captured;
  for (const image::Image& img : real_stack.value().stack.images) captured.images.push_back(image::to_rgb(img));
  captured.focus_D = focus;
  std::vector<double> dff_ms, mix_ms, filter_ms;
  for (int run = 0; run < o.runs; ++run) {
    auto depth = r.depth_from_focus->estimate(captured);
    if (!depth) return depth.error();
    auto setup = render::focal_stack_setup(mr.value(), scene::Eye::left, focus, w, h);
    if (!setup) return setup.error();
    setup.value().real_depth_D = depth.value().depth_D;
    setup.value().settings.filter = scene::CocFilter::sorted;  // the paper's, as reported
    auto rendered = r.focal->render(mr.value(), assets, scene::Eye::left, setup.value());
    if (!rendered) return rendered.error();
    const render::MixInputs in{&rendered.value().stack, &rendered.value().depth_D, &captured,
                               &depth.value().depth_D, setup.value().lens,
                               render::occlusion_tolerance_D(setup.value().settings)};
    auto mixed = r.mixer->mix(in, scene::MixMode::paper);
    if (!mixed) return mixed.error();
    dff_ms.push_back(depth.value().gpu_ms);
    filter_ms.push_back(rendered.value().gpu.filter_ms);
    mix_ms.push_back(mixed.value().gpu_ms);
    core::log_info("bench mix: run " + std::to_string(run + 1) + "/" + std::to_string(o.runs));
  }
  ordered_json doc = {{"bench", "mix"},
                      {"device", ctx.device_name()},
                      {"scene", o.scene.string()},
                      {"size", std::to_string(w) + "x" + std::to_string(h)},
                      {"focal_images", o.focal_images},
                      {"ms_depth_from_focus", round_to(median(dff_ms), 2)},
                      {"ms_mix", round_to(median(mix_ms), 2)},
                      {"ms_sorted_filter", round_to(median(filter_ms), 2)}};
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  return text;
}

}  // namespace mrfs::eval
