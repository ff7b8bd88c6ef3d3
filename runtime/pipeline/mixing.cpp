#include "runtime/pipeline/mixing.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "runtime/display/layout.h"

namespace mrfs::pipeline {
using core::make_error;

namespace {
bool has_phantoms(scene::Scene& s) {
  bool found = false;
  s.registry.view<scene::Mesh, scene::PhantomOccluder>().each(
      [&](core::Entity, scene::Mesh&, scene::PhantomOccluder& p) { found = found || p.enabled; });
  return found;
}

}  // namespace

image::Image diopters_of(const image::Image& depth_m) {
  image::Image out(depth_m.width, depth_m.height, 1);
  for (size_t i = 0; i < out.pixels.size(); ++i) {
    const float z = depth_m.pixels[i * size_t(depth_m.channels)];
    out.pixels[i] = std::isfinite(z) && z > 0 ? 1.0f / z : 0.0f;
  }
  return out;
}

image::Image fit_depth(const image::Image& d, int width, int height) {
  if (d.width == width && d.height == height) return d;
  const double scale = std::max(double(width) / d.width, double(height) / d.height);
  image::Image out(width, height, 1);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int sx = std::clamp(int(std::floor((x + 0.5 - width / 2.0) / scale + d.width / 2.0)),
                                0, d.width - 1);
      const int sy = std::clamp(int(std::floor((y + 0.5 - height / 2.0) / scale + d.height / 2.0)),
                                0, d.height - 1);
      out.at(x, y, 0) = d.at(sx, sy, 0);
    }
  return out;
}

const char* real_depth_source_name(scene::RealDepthSource source) {
  switch (source) {
    case scene::RealDepthSource::phantom: return "phantom";
    case scene::RealDepthSource::capture: return "capture";
    case scene::RealDepthSource::focus: return "focus";
  }
  return "?";
}

scene::RealDepth scene_mix_settings(scene::Scene& s) {
  std::optional<scene::RealDepth> found;
  s.registry.view<scene::RealDepth>().each([&](core::Entity, scene::RealDepth& r) {
    if (!found) found = r;
  });
  if (found) return *found;
  scene::RealDepth defaults;
  defaults.mix = has_phantoms(s) ? scene::MixMode::paper : scene::MixMode::over;
  return defaults;
}

core::Result<RealDepthMap> real_depth_map(const MixPasses& passes, scene::Scene& s,
                                          scene::AssetCache& assets, scene::Eye eye,
                                          const scene::RealDepth& settings,
                                          const image::FocalStack& captured,
                                          const image::Image* capture_depth_m, int width,
                                          int height) {
  RealDepthMap out;
  switch (settings.source) {
    case scene::RealDepthSource::phantom: {
      if (!has_phantoms(s))
        return make_error(
            "RealDepth.source phantom: the scene has no enabled PhantomOccluder with a Mesh");
      const core::Entity camera = render::find_camera(s, eye);
      if (camera.is_null())
        return make_error(std::string("RealDepth.source phantom: no RigCamera for the ") +
                          scene::eye_name(eye) + " eye");
      auto view = render::camera_view(s, camera, width, height);
      if (!view) return view.error();
      auto raster = passes.raster->render(s, assets, view.value(), nullptr, render::Draws::phantoms);
      if (!raster) return make_error("RealDepth.source phantom: " + raster.error().message);
      out.depth_D = diopters_of(raster.value().depth);
      out.gpu_ms = raster.value().raster_gpu_ms;
      return out;
    }
    case scene::RealDepthSource::capture: {
      if (!capture_depth_m || capture_depth_m->empty())
        return make_error(
            "RealDepth.source capture: the capture has no depth channel (Z, metres) with its "
            "frames; record a synthetic capture (it stores the true depth) or choose phantom or "
            "focus");
      out.depth_D = diopters_of(fit_depth(*capture_depth_m, width, height));
      return out;
    }
    case scene::RealDepthSource::focus: {
      image::FocalStack fitted;
      for (const image::Image& img : captured.images)
        fitted.images.push_back(image::resize_cover_rgb(img, width, height));
      fitted.focus_D = captured.focus_D;
      render::DepthFromFocusOptions o;
      o.min_confidence = settings.min_confidence;
      auto estimate = passes.depth_from_focus->estimate(fitted, o);
      if (!estimate) return make_error("RealDepth.source focus: " + estimate.error().message);
      out.depth_D = estimate.value().depth_D;
      out.gpu_ms = estimate.value().gpu_ms;
      out.focus = std::move(estimate.value());
      return out;
    }
  }
  return make_error("RealDepth.source: unknown value");
}

core::Result<MrStack> mix_mr_stack(const MixPasses& passes, scene::Scene& s,
                                   scene::AssetCache& assets, scene::Eye eye,
                                   const image::FocalStack& captured,
                                   std::span<const double> focus_D, int width, int height,
                                   const image::Image* capture_depth_m,
                                   const RealDepthMap* known_real) {
  MrStack out;
  out.settings = scene_mix_settings(s);
  const std::vector<double> focus(focus_D.begin(), focus_D.end());
  auto backgrounds = display::resample_stack(captured, focus);
  if (!backgrounds) return make_error("capture: " + backgrounds.error().message);
  image::FocalStack fitted;
  for (const image::Image& img : backgrounds.value().images)
    fitted.images.push_back(image::resize_cover_rgb(img, width, height));
  fitted.focus_D = focus;
  auto setup = render::focal_stack_setup(s, eye, focus_D, width, height);
  if (!setup) return setup.error();
  setup.value().keep_depth = render::mix_uses_depth(out.settings.mix);
  if (setup.value().keep_depth) {
    if (known_real) {
      out.real = *known_real;
      out.real.gpu_ms = 0;  // made, and timed, by the earlier call
    } else {
      auto real = real_depth_map(passes, s, assets, eye, out.settings, captured, capture_depth_m,
                                 width, height);
      if (!real) return real.error();
      out.real = std::move(real.value());
    }
    setup.value().real_depth_D = out.real.depth_D;
  }
  auto rendered = passes.focal->render(s, assets, eye, setup.value());
  if (!rendered) return rendered.error();
  out.render_gpu_ms = rendered.value().gpu.views_ms + rendered.value().gpu.stack_ms();
  const render::MixInputs in{&rendered.value().stack, &rendered.value().depth_D, &fitted,
                             &out.real.depth_D, setup.value().lens,
                             render::occlusion_tolerance_D(setup.value().settings)};
  auto mixed = passes.mixer->mix(in, out.settings.mix);
  if (!mixed) return make_error(std::string("mixing (") + render::mix_mode_name(out.settings.mix) +
                                "): " + mixed.error().message);
  out.stack = std::move(mixed.value().stack);
  out.rendered = std::move(rendered.value().stack);
  out.mix_gpu_ms = mixed.value().gpu_ms;
  return out;
}

}  // namespace mrfs::pipeline
