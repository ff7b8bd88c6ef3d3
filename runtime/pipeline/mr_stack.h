// The MR focal stack of a scene as the display stage receives it: the scene's virtual content
// rendered as a focal stack (its FocalStackSettings) "over" its recorded capture, whose frames
// are interpolated to each focus distance. (Phantom occlusion and real blur over virtual, the
// rest of the paper's section 5.2 mixing, are not applied here.)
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

namespace mrfs::pipeline {

// The raster renderer and the focal-stack renderer on top of it, as the evaluations use them.
struct Renderers {
  std::unique_ptr<render::Renderer> raster;
  std::unique_ptr<render::FocalStackRenderer> focal;
};
core::Result<Renderers> make_renderers(gpu::Context& ctx);

// The stack's images cover-fitted to width x height, as RGB.
image::FocalStack fit_stack(const image::FocalStack& stack, int width, int height);

// Every frame of the scene's CaptureBackground, cover-fitted to width x height, as a focal
// stack (linear RGB).
core::Result<image::FocalStack> capture_stack(scene::Scene& scene, int width, int height);

// The render of `eye` over `capture` (from capture_stack) at each focus distance: linear RGB.
core::Result<image::FocalStack> mr_focal_stack(render::FocalStackRenderer& renderer,
                                               scene::Scene& scene, scene::AssetCache& assets,
                                               const image::FocalStack& capture,
                                               std::span<const double> focus_D, int width,
                                               int height, scene::Eye eye = scene::Eye::left);

// The scene's DisplayLayout component as the display runtime's layout, validated (errors name
// the component); nothing if the scene has none.
core::Result<std::optional<display::Layout>> scene_display_layout(scene::Scene& scene);

}  // namespace mrfs::pipeline
