// Thin-lens defocus for a camera behind a focus-tunable lens, or an eye: the image distance is
// fixed and the optical power changes, so the blur is a cone from the aperture whose angular
// diameter is aperture * |object_D - focus_D| (exact for a fixed image distance).
#pragma once

namespace mrfs::optics {

struct LensModel {
  double aperture_m = 0.004;  // aperture (camera) or pupil (eye) diameter
  double fov_y_deg = 30.0;    // vertical field of view of the whole image
  int height_px = 602;        // vertical resolution the blur is measured in

  // Focal length in pixels: pixels per radian at the image centre.
  double focal_length_px() const;
};

// Diameter in pixels of the circle of confusion of a point at object_D seen by a lens
// focused at focus_D.
double coc_diameter_px(const LensModel& lens, double focus_D, double object_D);

}  // namespace mrfs::optics
