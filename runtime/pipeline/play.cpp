#include "runtime/pipeline/play.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/image/exr_io.h"
#include "engine/image/png_io.h"
#include "engine/render/focal_stack.h"
#include "engine/render/renderer.h"
#include "engine/scene/scene_file.h"
#include "runtime/display/decomposer.h"
#include "runtime/motion/compensator.h"
#include "runtime/pipeline/capture_sweep.h"
#include "runtime/pipeline/frame_pipeline.h"
#include "runtime/pipeline/mixing.h"
#include "runtime/pipeline/mr_stack.h"
#include "runtime/rig/capture_folder.h"

namespace mrfs::pipeline {
namespace fs = std::filesystem;
using core::make_error;

namespace {
// Straight (un-premultiplied) colour with alpha, as PNG viewers expect.
image::Image straight_alpha(const image::Image& premultiplied) {
  image::Image out = premultiplied;
  for (size_t i = 0; i < out.pixels.size(); i += 4) {
    const float a = out.pixels[i + 3];
    for (int c = 0; c < 3; ++c) out.pixels[i + c] = a > 0 ? out.pixels[i + c] / a : 0.0f;
  }
  return out;
}

image::Image channel(const image::Image& src, int c) {
  image::Image out(src.width, src.height, 1);
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) out.at(x, y, 0) = src.at(x, y, c);
  return out;
}

// One EXR per eye holding the composite (R, G, B), the render (render.R/G/B/A, premultiplied)
// and linear depth (Z, metres, +inf where nothing was drawn).
core::Status write_eye_exr(const fs::path& path, const render::RenderedView& v,
                           const image::ExrAttributes& attributes) {
  const bool has_composite = !v.composite.empty();
  std::vector<std::string> names;
  if (has_composite) names = {"R", "G", "B"};
  for (const char* n : {"render.R", "render.G", "render.B", "render.A", "Z"}) names.push_back(n);
  image::Image all(v.color.width, v.color.height, int(names.size()));
  for (int y = 0; y < all.height; ++y)
    for (int x = 0; x < all.width; ++x) {
      int k = 0;
      if (has_composite)
        for (int c = 0; c < 3; ++c) all.at(x, y, k++) = v.composite.at(x, y, c);
      for (int c = 0; c < 4; ++c) all.at(x, y, k++) = v.color.at(x, y, c);
      all.at(x, y, k) = v.depth.at(x, y, 0);
    }
  return image::write_exr(path, all, names, attributes);
}
// Writes every output file of one eye, in order; the first failure stops and is returned.
core::Result<std::vector<fs::path>> write_eye_files(const fs::path& dir, const std::string& base,
                                                    const render::RenderedView& v,
                                                    const image::ExrAttributes& attributes) {
  using Writer = std::function<core::Status(const fs::path&)>;
  std::vector<std::pair<std::string, Writer>> writers = {
      {".exr", [&](const fs::path& p) { return write_eye_exr(p, v, attributes); }},
      {"_render.png",
       [&](const fs::path& p) {
         return image::write_png(p, straight_alpha(v.color), image::PngEncoding::srgb);
       }},
      {"_alpha.png",
       [&](const fs::path& p) {
         return image::write_png(p, channel(v.color, 3), image::PngEncoding::raw);
       }},
      {"_depth.png", [&](const fs::path& p) { return image::write_png16(p, v.depth, 1000.0f); }},
  };
  if (!v.composite.empty())
    writers.insert(writers.begin() + 1, {".png", [&](const fs::path& p) {
                                           return image::write_png(p, v.composite,
                                                                   image::PngEncoding::srgb);
                                         }});
  std::vector<fs::path> files;
  for (const auto& [suffix, write] : writers) {
    const fs::path path = dir / (base + suffix);
    if (auto s = write(path); !s) return s.error();
    files.push_back(path);
  }
  return files;
}
// The MR focal stack (the render mixed with the capture at the same distances) as one sheet
// of thumbnails (a quarter of the size each, near focus first, row by row), linear RGB.
image::Image stack_sheet(const image::FocalStack& mixed) {
  const int w = std::max(1, mixed.images[0].width / 4), h = std::max(1, mixed.images[0].height / 4);
  std::vector<image::Image> thumbnails;
  for (const image::Image& img : mixed.images)
    thumbnails.push_back(image::resize_bilinear(img, w, h));
  return image::tile(thumbnails, 4, 0, 0.0f);
}

// The real depth map: <base>_real_depth.exr (Z in metres, +inf where far or unknown; D in
// diopters; and the depth-from-focus confidence when that was the source) and
// <base>_real_depth.png (grey: 1 D per fifth of the range, near bright, far black).
core::Result<std::vector<fs::path>> write_real_depth(const fs::path& base, const RealDepthMap& real,
                                                     const image::ExrAttributes& attributes) {
  const image::Image& d = real.depth_D;
  const bool has_confidence = real.focus.has_value();
  image::Image all(d.width, d.height, has_confidence ? 3 : 2);
  image::Image grey(d.width, d.height, 1);
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      const float D = d.at(x, y, 0);
      all.at(x, y, 0) = D > 0 ? 1.0f / D : std::numeric_limits<float>::infinity();
      all.at(x, y, 1) = D;
      if (has_confidence) all.at(x, y, 2) = real.focus->confidence.at(x, y, 0);
      grey.at(x, y, 0) = std::clamp(D / 5.0f, 0.0f, 1.0f);
    }
  std::vector<std::string> names = {"Z", "D"};
  if (has_confidence) names.push_back("confidence");
  const fs::path exr = base.string() + "_real_depth.exr", png = base.string() + "_real_depth.png";
  if (auto s = image::write_exr(exr, all, names, attributes); !s) return s.error();
  if (auto s = image::write_png(png, grey, image::PngEncoding::raw); !s) return s.error();
  return std::vector<fs::path>{exr, png};
}

nlohmann::ordered_json mix_summary(const MrStack& m) {
  nlohmann::ordered_json j = {{"mode", render::mix_mode_name(m.settings.mix)},
                              {"real_depth_source", m.settings.mix == scene::MixMode::over
                                                        ? "none"
                                                        : real_depth_source_name(m.settings.source)},
                              {"real_depth_gpu_ms", m.real.gpu_ms},
                              {"focal_stack_gpu_ms", m.render_gpu_ms},
                              {"mix_gpu_ms", m.mix_gpu_ms}};
  if (m.real.focus) j["confident_fraction"] = m.real.focus->confident_fraction();
  return j;
}

struct Shown {
  std::vector<fs::path> files;
  nlohmann::ordered_json summary;
};

// One eye's MR focal stack decomposed onto the display's panels, through the frame pipeline's
// stages after motion (the capture's stack is compensated already): <base>_panels.exr (focus_D
// = panel position), <base>_panels.png (the panels side by side) and <base>_perceived.png (what
// an eye focused at the near end, centre and far end of the volume sees, left to right).
core::Result<Shown> show_on_display(FramePipeline& pipeline, const image::FocalStack& capture,
                                    const image::Image& capture_depth_m,
                                    const RealDepthMap* known_real, scene::Eye eye,
                                    const fs::path& base, const image::ExrAttributes& attributes) {
  auto frame = pipeline.process_compensated(eye, capture, capture_depth_m, 0, known_real);
  if (!frame) return frame.error();
  const display::Layout& l = frame.value().display.layout;
  const std::vector<double>& focus = frame.value().display.stack_focus_D;
  const display::PanelImages& p = frame.value().panels;
  Shown out;
  const fs::path exr = base.string() + "_panels.exr", png = base.string() + "_panels.png",
                 seen = base.string() + "_perceived.png";
  if (auto s = image::write_exr_stack(exr, {p.images, p.panel_D}, attributes); !s) return s.error();
  if (auto s = image::write_png(png, image::tile(p.images, int(p.images.size()), 4, 1.0f),
                                image::PngEncoding::srgb);
      !s)
    return s.error();
  std::vector<image::Image> views;
  for (double f : {focus.front(), l.center_D, focus.back()})
    views.push_back(display::perceive(p, l, f));  // write_png clamps sums beyond 1
  if (auto s = image::write_png(seen, image::tile(views, 3, 4, 1.0f), image::PngEncoding::srgb); !s)
    return s.error();
  out.files = {exr, png, seen};
  core::log_info("play: " + base.filename().string() + " eye on the display (" +
                 display::layout_name(l) + " at " + std::to_string(l.center_D) +
                 " D): " + std::to_string(p.timings.iterations) + " " +
                 display::solver_name(l.solver) + " iterations, " +
                 std::to_string(p.timings.precompute_ms + p.timings.iterations_ms) + " ms GPU");
  out.summary = {{"layout", display::layout_name(l)},
                 {"center_D", l.center_D},
                 {"panel_D", p.panel_D},
                 {"focus_D", focus},
                 {"solver", display::solver_name(l.solver)},
                 {"iterations", p.timings.iterations},
                 {"precompute_gpu_ms", p.timings.precompute_ms},
                 {"iterations_gpu_ms", p.timings.iterations_ms},
                 {"mix", mix_summary(frame.value().mixed)},
                 {"perceived_at_D", {focus.front(), l.center_D, focus.back()}}};
  return out;
}

}  // namespace

core::Result<PlayResult> play(gpu::Context& ctx, const PlayOptions& options) {
  auto loaded = scene::load_scene(options.scene);
  if (!loaded) return loaded.error();
  scene::Scene& sc = loaded.value();

  image::Image background;
  std::string background_note = "none";
  std::optional<rig::Capture> capture_used;
  size_t background_frame = 0;
  core::Entity bg_entity = core::null_entity;
  sc.registry.view<scene::CaptureBackground>().each([&](core::Entity e, scene::CaptureBackground&) {
    if (bg_entity.is_null()) bg_entity = e;
  });
  if (!bg_entity.is_null()) {
    const auto& bg = sc.registry.get<scene::CaptureBackground>(bg_entity);
    auto capture = rig::load_capture(sc.resolve(bg.capture));
    if (!capture)
      return make_error(options.scene.string() +
                        ": CaptureBackground.capture: " + capture.error().message);
    const int frame = options.frame >= 0 ? options.frame : bg.frame;
    if (size_t(frame) >= capture.value().frames.size())
      return make_error("capture frame " + std::to_string(frame) +
                        " out of range (the capture has " +
                        std::to_string(capture.value().frames.size()) + " frames)");
    auto img = rig::read_capture_frame(capture.value(), size_t(frame));
    if (!img) return img.error();
    capture_used = capture.value();
    background_frame = size_t(frame);
    background = std::move(img.value());
    background_note = capture.value().folder.string() + " frame " + std::to_string(frame) + " (" +
                      std::to_string(capture.value().frames[size_t(frame)].focus_D) + " D)";
  }

  auto made = make_renderers(ctx);
  if (!made) return made.error();
  Renderers& renderers = made.value();
  // The rendered focal stack J_r matches the capture's focal stack at the shown frame: one
  // image per focus distance, compensated for motion, at the left camera's (or the first
  // camera's) size.
  PlayResult result;
  std::vector<double> stack_focus;
  std::vector<image::Image> stack_frames;
  image::Image capture_depth_m;  // recorded with the capture, if it was
  nlohmann::ordered_json capture_json;
  if (capture_used && render::has_visible_content(sc)) {
    core::Entity cam = render::find_camera(sc, scene::Eye::left);
    if (cam.is_null()) cam = render::find_camera(sc, scene::Eye::right);
    if (cam.is_null()) return make_error(options.scene.string() + ": no RigCamera in the scene");
    auto view = render::camera_view(sc, cam, options.width_px, options.height_px);
    if (!view) return view.error();
    auto cs = capture_sweep(ctx, *capture_used, background_frame, options.motion,
                            view.value().width_px, view.value().height_px);
    if (!cs) return make_error(capture_used->folder.string() + ": " + cs.error().message);
    stack_focus = cs.value().stack.focus_D;
    stack_frames = cs.value().stack.images;
    capture_depth_m = cs.value().depth_m;
    const fs::path exr = options.out / "capture_stack.exr";
    result.capture_stack = exr;
    if (auto st =
            image::write_exr_stack(exr, cs.value().stack,
                                   {{"mrfs.capture", capture_used->folder.string()},
                                    {"mrfs.motion", motion::flow_method_name(cs.value().method)}});
        !st)
      return st.error();
    const motion::MotionTimings& t = cs.value().timings;
    capture_json = {{"file", exr.string()},
                    {"frames", {cs.value().first, cs.value().last}},
                    {"motion", motion::flow_method_name(cs.value().method)},
                    {"flows", t.flows},
                    {"concatenations", t.concatenations},
                    {"flow_ms", t.flow_ms},
                    {"concat_ms", t.concat_ms},
                    {"remap_ms", t.remap_ms}};
    core::log_info("play: capture stack of frames " + std::to_string(cs.value().first) + ".." +
                   std::to_string(cs.value().last) + ", motion " +
                   motion::flow_method_name(cs.value().method) + " (" + std::to_string(t.flows) +
                   " flows, " + std::to_string(t.flow_ms + t.concat_ms + t.remap_ms) +
                   " ms for the last frame)");
  }
  // The layered display: the MR stack at the focus distances of the scene's DisplayLayout,
  // decomposed onto its panels (processed at the render size).
  std::unique_ptr<FramePipeline> display_pipeline;
  image::FocalStack capture_frames;
  if (capture_used && render::has_visible_content(sc)) {
    auto layout = scene_display_layout(sc);
    if (!layout) return make_error(options.scene.string() + ": " + layout.error().message);
    const core::Entity cam = render::find_camera(sc, scene::Eye::left);
    if (layout.value() && !cam.is_null()) {
      auto view = render::camera_view(sc, cam, options.width_px, options.height_px);
      if (!view) return view.error();
      // The pipeline owns its scene: a second copy of the one played.
      auto own = scene::load_scene(options.scene);
      if (!own) return own.error();
      FramePipelineSettings settings;
      settings.width_px = view.value().width_px;
      settings.height_px = view.value().height_px;
      settings.motion = motion::FlowMethod::none;  // the stack is compensated above
      auto p = FramePipeline::create(ctx, std::move(own.value()), settings);
      if (!p) return make_error(options.scene.string() + ": DisplayLayout: " + p.error().message);
      display_pipeline = std::move(p.value());
      capture_frames =
          fit_stack({stack_frames, stack_focus}, settings.width_px, settings.height_px);
    }
  }
  scene::AssetCache assets;
  nlohmann::ordered_json summary = {{"scene", options.scene.string()},
                                    {"background", background_note},
                                    {"device", ctx.device_name()}};
  if (!capture_json.empty()) summary["capture_stack"] = capture_json;
  for (scene::Eye eye : {scene::Eye::left, scene::Eye::right}) {
    const core::Entity cam = render::find_camera(sc, eye);
    if (cam.is_null()) continue;
    auto view = render::camera_view(sc, cam, options.width_px, options.height_px);
    if (!view) return view.error();
    auto rendered = renderers.raster->render(sc, assets, view.value(),
                                             background.empty() ? nullptr : &background);
    if (!rendered) return rendered.error();
    const render::RenderedView& v = rendered.value();
    EyeOutput out{eye,
                  {},
                  v.raster_gpu_ms,
                  v.composite_gpu_ms,
                  view.value().width_px,
                  view.value().height_px};
    const std::string base = scene::eye_name(eye);
    const image::ExrAttributes attributes = {{"mrfs.scene", options.scene.string()},
                                             {"mrfs.eye", base},
                                             {"mrfs.background", background_note}};
    auto written = write_eye_files(options.out, base, v, attributes);
    if (!written) return written.error();
    out.files = std::move(written.value());
    nlohmann::ordered_json mix_json;
    std::optional<RealDepthMap> eye_real;  // the display's stack (same size) reuses it
    if (!stack_focus.empty()) {
      const image::FocalStack capture_at_frame{stack_frames, stack_focus};
      auto mixed = mix_mr_stack(renderers.passes(), sc, assets, eye, capture_at_frame, stack_focus,
                                view.value().width_px, view.value().height_px, &capture_depth_m);
      if (!mixed)
        return make_error(options.scene.string() + ": focal stack: " + mixed.error().message);
      const MrStack& m = mixed.value();
      const fs::path exr = options.out / (base + "_stack.exr");
      const fs::path png = options.out / (base + "_stack.png");
      if (auto st = image::write_exr_stack(exr, m.rendered, attributes); !st) return st.error();
      if (auto st = image::write_png(png, stack_sheet(m.stack), image::PngEncoding::srgb); !st)
        return st.error();
      out.files.push_back(exr);
      out.files.push_back(png);
      if (!m.real.depth_D.empty()) {
        auto depth_files = write_real_depth(options.out / base, m.real, attributes);
        if (!depth_files) return depth_files.error();
        for (const auto& f : depth_files.value()) out.files.push_back(f);
      }
      out.stack_gpu_ms = m.render_gpu_ms;
      mix_json = mix_summary(m);
      if (!m.real.depth_D.empty()) eye_real = m.real;
      core::log_info(std::string("play: ") + base + " eye focal stack of " +
                     std::to_string(stack_focus.size()) + " images, " +
                     std::to_string(out.stack_gpu_ms) + " ms GPU; mixed " +
                     render::mix_mode_name(m.settings.mix) + " (real depth: " +
                     mix_json["real_depth_source"].get<std::string>() + ") in " +
                     std::to_string(m.mix_gpu_ms) + " ms GPU");
    }
    nlohmann::ordered_json display_json;
    if (display_pipeline) {
      // The display is processed at the render's size (above): the same real depth map.
      auto shown = show_on_display(*display_pipeline, capture_frames, capture_depth_m,
                                   eye_real ? &*eye_real : nullptr, eye, options.out / base,
                                   attributes);
      if (!shown) return make_error(options.scene.string() + ": display: " + shown.error().message);
      display_json = shown.value().summary;
      for (const auto& f : shown.value().files) out.files.push_back(f);
    }
    core::log_info(std::string("play: ") + base + " eye rendered " + std::to_string(out.width_px) +
                   "x" + std::to_string(out.height_px) + ", raster " +
                   std::to_string(v.raster_gpu_ms) + " ms GPU");
    nlohmann::ordered_json files = nlohmann::ordered_json::array();
    for (const auto& f : out.files) files.push_back(f.string());
    summary["eyes"].push_back({{"eye", base},
                               {"width_px", out.width_px},
                               {"height_px", out.height_px},
                               {"raster_gpu_ms", v.raster_gpu_ms},
                               {"composite_gpu_ms", v.composite_gpu_ms},
                               {"focal_stack_gpu_ms", out.stack_gpu_ms},
                               {"focal_stack_focus_D", stack_focus},
                               {"mix", mix_json},
                               {"display", display_json},
                               {"files", files}});
    result.eyes.push_back(std::move(out));
  }
  if (result.eyes.empty())
    return make_error(options.scene.string() + ": no RigCamera in the scene");
  result.summary = options.out / "play.json";
  if (auto s = core::write_text_file_atomically(result.summary, summary.dump(2) + "\n"); !s)
    return s.error();
  return result;
}

}  // namespace mrfs::pipeline
