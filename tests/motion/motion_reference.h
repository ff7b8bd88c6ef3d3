// Plain C++ references of the motion kernels (shaders/patchmatch.comp, flow_concat.comp,
// flow_remap.comp), written from the same rules so that the GPU results can be compared.
#pragma once

#include "runtime/motion/flow.h"
#include "runtime/motion/motion_kernels.h"

namespace mrfs::test {

motion::FlowField reference_patchmatch(const image::Image& a, const image::Image& b,
                                       const motion::PatchMatchOptions& options);
motion::FlowField reference_concatenate(const motion::FlowField& ab, const motion::FlowField& bc);
image::Image reference_remap(const image::Image& src, const motion::FlowField& flow);  // RGBA

// A detailed test image: smoothed hash noise in three channels, shifted by (dx, dy) pixels
// (the content at p comes from p - shift, so the flow from the shifted image back to the
// unshifted one is -shift... i.e. the flow from unshifted to shifted is +shift).
image::Image textured(int width, int height, float dx = 0, float dy = 0, uint32_t seed = 7);

}  // namespace mrfs::test
