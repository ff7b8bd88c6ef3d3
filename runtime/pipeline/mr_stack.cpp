#include "runtime/pipeline/mr_stack.h"

#include "runtime/display/layout.h"
#include "runtime/rig/capture_folder.h"

namespace mrfs::pipeline {
using core::make_error;

core::Result<Renderers> make_renderers(gpu::Context& ctx) {
  Renderers r;
  auto raster = render::Renderer::create(ctx);
  if (!raster) return raster.error();
  r.raster = std::move(raster.value());
  auto focal = render::FocalStackRenderer::create(ctx, *r.raster);
  if (!focal) return focal.error();
  r.focal = std::move(focal.value());
  auto mixer = render::Mixer::create(ctx);
  if (!mixer) return mixer.error();
  r.mixer = std::move(mixer.value());
  auto dff = render::DepthFromFocus::create(ctx);
  if (!dff) return dff.error();
  r.depth_from_focus = std::move(dff.value());
  return r;
}

image::FocalStack fit_stack(const image::FocalStack& stack, int width, int height) {
  image::FocalStack out;
  for (const image::Image& img : stack.images)
    out.images.push_back(image::resize_cover_rgb(img, width, height));
  out.focus_D = stack.focus_D;
  return out;
}

core::Result<image::FocalStack> capture_stack(scene::Scene& s, int width, int height) {
  const scene::CaptureBackground* bg = nullptr;
  s.registry.view<scene::CaptureBackground>().each(
      [&](core::Entity, scene::CaptureBackground& c) { bg = bg ? bg : &c; });
  if (!bg) return make_error("the scene has no CaptureBackground");
  auto capture = rig::load_capture(s.resolve(bg->capture));
  if (!capture)
    return make_error("CaptureBackground.capture: " + capture.error().message +
                      " (import it first, e.g. `mrfs capture import`, see the README)");
  image::FocalStack frames;
  for (size_t i = 0; i < capture.value().frames.size(); ++i) {
    auto frame = rig::read_capture_frame(capture.value(), i);
    if (!frame) return frame.error();
    frames.images.push_back(std::move(frame.value()));
    frames.focus_D.push_back(capture.value().frames[i].focus_D);
  }
  return fit_stack(frames, width, height);
}

core::Result<image::FocalStack> mr_focal_stack(Renderers& renderers, scene::Scene& s,
                                               scene::AssetCache& assets,
                                               const image::FocalStack& capture,
                                               std::span<const double> focus_D, int width,
                                               int height, scene::Eye eye) {
  auto mixed = mix_mr_stack(renderers.passes(), s, assets, eye, capture, focus_D, width, height);
  if (!mixed) return mixed.error();
  return std::move(mixed.value().stack);
}

core::Result<std::optional<display::Layout>> scene_display_layout(scene::Scene& s) {
  const scene::DisplayLayout* c = nullptr;
  s.registry.view<scene::DisplayLayout>().each(
      [&](core::Entity, scene::DisplayLayout& d) { c = c ? c : &d; });
  if (!c) return std::optional<display::Layout>();
  display::Layout l;
  l.panels = c->panels;
  l.volume_D = c->volume_D;
  l.center_D = c->center_D;
  l.ftl_min_D = c->ftl_min_D;
  l.ftl_max_D = c->ftl_max_D;
  l.panel_width_px = c->panel_width_px;
  l.panel_height_px = c->panel_height_px;
  l.fov_x_deg = c->fov_x_deg;
  l.fov_y_deg = c->fov_y_deg;
  l.processing_width_px = c->processing_width_px;
  l.processing_height_px = c->processing_height_px;
  l.pupil_mm = c->pupil_mm;
  l.stack_spacing_D = c->stack_spacing_D;
  l.solver = display::Solver(int(c->solver));  // same order in both enums
  l.iterations = c->iterations;
  l.weighted_iterations = c->weighted_iterations;
  if (auto st = display::validate(l); !st)
    return make_error("DisplayLayout: " + st.error().message);
  return std::optional<display::Layout>(l);
}

}  // namespace mrfs::pipeline
