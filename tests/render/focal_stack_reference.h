// Plain C++ references of the focal-stack passes (engine/render/focal_stack.h), written from the
// paper's description with straightforward loops: MPI generation from a primary and secondary
// views, edge dilation, per-focal-image CoC filtering with back-to-front "over", and DDC.
#pragma once

#include <span>
#include <vector>

#include "engine/image/image.h"
#include "engine/render/focal_stack.h"

namespace mrfs::test {

struct ReferenceMpi {
  std::vector<image::Image> planes;  // RGBA premultiplied, plane 0 farthest
  std::vector<int> primary_plane;    // per pixel; -1 where the primary shows nothing
};

ReferenceMpi reference_mpi(std::span<const render::HostView> views,
                           const render::FocalStackSetup& setup);
void reference_dilate(ReferenceMpi& mpi, const render::FocalStackSetup& setup);
// With setup.real_depth_D, a plane is not composited at pixels where the real surface is
// nearer than the plane by more than occlusion_tolerance_D; depth_D (if given) receives the
// alpha-weighted diopters composited per focal image.
image::FocalStack reference_filter(const std::vector<image::Image>& planes,
                                   const render::FocalStackSetup& setup,
                                   std::vector<image::Image>* depth_D = nullptr);
image::FocalStack reference_ddc(const render::HostView& view, const render::FocalStackSetup& setup);

}  // namespace mrfs::test
