// The perceived-image model of an additive layered display: an eye focused at focus_D sees the
// sum of the panel images, each blurred by the eye's defocus PSF for that panel's distance (a
// disk whose diameter is pupil * |focus_D - panel_D| in radians; paper section 6.1, equation 1).
#pragma once

#include <span>

#include "engine/optics/lens.h"
#include "engine/optics/psf.h"

namespace mrfs::optics {

// The eye's PSF for a panel (or any point) at panel_D while it focuses at focus_D; `eye` is the
// pupil (aperture_m) and the angular resolution of the images (fov_y_deg over height_px).
Kernel eye_psf(const LensModel& eye, double focus_D, double panel_D);

// out = sum over k of panels[k] convolved with eye_psf(eye, focus_D, panel_D[k]). Every panel
// and out have the shape `grid`; out is overwritten.
void perceive(std::span<const std::span<const float>> panels, std::span<const double> panel_D,
              PixelGrid grid, const LensModel& eye, double focus_D, std::span<float> out);

}  // namespace mrfs::optics
