// Plain C++ references of the mixing pass (engine/render/mixer.h) and of depth from focus
// (engine/render/depth_from_focus.h), written from their descriptions with straightforward
// loops, for the GPU kernels to be compared with on small images.
#pragma once

#include <vector>

#include "engine/image/image.h"
#include "engine/render/depth_from_focus.h"
#include "engine/render/mixer.h"

namespace mrfs::test {

image::FocalStack reference_mix(const render::MixInputs& in, scene::MixMode mode);

struct ReferenceDepthFromFocus {
  image::Image depth_D, confidence, all_in_focus;
};
ReferenceDepthFromFocus reference_depth_from_focus(const image::FocalStack& stack,
                                                   const render::DepthFromFocusOptions& o);

}  // namespace mrfs::test
