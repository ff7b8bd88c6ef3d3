// The MR focal stack of a scene as the display stage receives it: the scene's virtual content
// rendered as a focal stack (its FocalStackSettings) and mixed (its RealDepth: occlusion by the
// real depth, real blur over virtual; runtime/pipeline/mixing.h) with its recorded capture,
// whose frames are interpolated to each focus distance.
#pragma once

#include <memory>
#include <optional>
#include <span>

#include "engine/core/result.h"
#include "engine/image/image.h"
#include "engine/render/focal_stack.h"
#include "engine/render/renderer.h"
#include "engine/scene/assets.h"
#include "engine/scene/scene.h"
#include "runtime/display/layout.h"
#include "runtime/pipeline/mixing.h"

namespace mrfs::pipeline {

// The raster renderer, the focal-stack renderer on top of it, and the mixing passes.
struct Renderers {
  std::unique_ptr<render::Renderer> raster;
  std::unique_ptr<render::FocalStackRenderer> focal;
  std::unique_ptr<render::Mixer> mixer;
  std::unique_ptr<render::DepthFromFocus> depth_from_focus;
  MixPasses passes() const {
    return {raster.get(), focal.get(), mixer.get(), depth_from_focus.get()};
  }
};
core::Result<Renderers> make_renderers(gpu::Context& ctx);

// The stack's images cover-fitted to width x height, as RGB.
image::FocalStack fit_stack(const image::FocalStack& stack, int width, int height);

// Every frame of the scene's CaptureBackground, cover-fitted to width x height, as a focal
// stack (linear RGB).
core::Result<image::FocalStack> capture_stack(scene::Scene& scene, int width, int height);

// The render of `eye` mixed with `capture` (from capture_stack) at each focus distance (the
// scene's RealDepth decides how): linear RGB.
core::Result<image::FocalStack> mr_focal_stack(Renderers& renderers, scene::Scene& scene,
                                               scene::AssetCache& assets,
                                               const image::FocalStack& capture,
                                               std::span<const double> focus_D, int width,
                                               int height, scene::Eye eye = scene::Eye::left);

// The scene's DisplayLayout component as the display runtime's layout, validated (errors name
// the component); nothing if the scene has none.
core::Result<std::optional<display::Layout>> scene_display_layout(scene::Scene& scene);

}  // namespace mrfs::pipeline
