#include "runtime/pipeline/mr_stack.h"

#include "runtime/display/layout.h"
#include "runtime/rig/capture_folder.h"

namespace mrfs::pipeline {
using core::make_error;

core::Result<image::FocalStack> capture_stack(scene::Scene& s, int width, int height) {
  const scene::CaptureBackground* bg = nullptr;
  s.registry.view<scene::CaptureBackground>().each(
      [&](core::Entity, scene::CaptureBackground& c) { bg = bg ? bg : &c; });
  if (!bg) return make_error("the scene has no CaptureBackground");
  auto capture = rig::load_capture(s.resolve(bg->capture));
  if (!capture)
    return make_error("CaptureBackground.capture: " + capture.error().message +
                      " (import it first, e.g. `mrfs capture import`, see the README)");
  image::FocalStack out;
  for (size_t i = 0; i < capture.value().frames.size(); ++i) {
    auto frame = rig::read_capture_frame(capture.value(), i);
    if (!frame) return frame.error();
    image::Image rgb = image::resize_cover(frame.value(), width, height);
    image::Image three(width, height, 3);
    for (size_t p = 0; p < size_t(width) * height; ++p)
      for (int c = 0; c < 3; ++c) three.pixels[p * 3 + c] = rgb.pixels[p * rgb.channels + c];
    out.images.push_back(std::move(three));
    out.focus_D.push_back(capture.value().frames[i].focus_D);
  }
  return out;
}

core::Result<image::FocalStack> mr_focal_stack(render::FocalStackRenderer& renderer,
                                               scene::Scene& s, scene::AssetCache& assets,
                                               const image::FocalStack& capture,
                                               std::span<const double> focus_D, int width,
                                               int height) {
  const std::vector<double> focus(focus_D.begin(), focus_D.end());
  auto backgrounds = display::resample_stack(capture, focus);
  if (!backgrounds) return make_error("capture: " + backgrounds.error().message);
  auto rendered = renderer.render(s, assets, scene::Eye::left, focus_D, width, height);
  if (!rendered) return rendered.error();
  image::FocalStack out;
  for (size_t i = 0; i < focus.size(); ++i) {
    out.images.push_back(
        image::over(rendered.value().stack.images[i], backgrounds.value().images[i]));
    out.focus_D.push_back(focus[i]);
  }
  return out;
}

}  // namespace mrfs::pipeline
