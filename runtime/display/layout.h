// The layered display of one eye (paper sections 3.1 and 6): N additive panels spanning a volume
// of volume_D diopters around center_D, which a display-side focus-tunable lens moves within
// [ftl_min_D, ftl_max_D]; the focal stack the panels are decomposed from is sampled every
// stack_spacing_D across that volume. A varifocal display is the same with one panel.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/image/image.h"
#include "engine/optics/lens.h"

namespace mrfs::display {

enum class Solver {
  weighted_sart,  // SART with the focal-image weights of equation 3 (the paper's method)
  sart,           // conventional SART, equation 2
  fourier,        // least squares per spatial frequency, then clamped (Mercier et al. 2017)
};
const char* solver_name(Solver solver);
core::Result<Solver> solver_from_name(const std::string& name);

struct Layout {
  int panels = 2;
  double volume_D = 0.6;
  double center_D = 1.5;
  double ftl_min_D = 0.67;  // range the display FTL can place the volume centre in
  double ftl_max_D = 4.0;
  int panel_width_px = 1440;
  int panel_height_px = 1440;
  double fov_x_deg = 50.0;
  double fov_y_deg = 30.0;
  int processing_width_px = 1024;
  int processing_height_px = 602;
  double pupil_mm = 4.0;         // the eye's pupil: its PSF is a disk of this diameter
  double stack_spacing_D = 0.1;  // focal images every stack_spacing_D across the volume
  Solver solver = Solver::weighted_sart;
  int iterations = 4;  // SART iterations (after the fourier solve: refinement)
  // weighted_sart: how many of the iterations use the weights; the rest are plain SART. The
  // weighted iterations get close fast but then drift to their own fixed point, which lies
  // below the least-squares optimum; plain ones from there keep improving (content/eval,
  // 2L-0.6D at 1024x602: 3 weighted then plain gives 38.01 / 38.05 / 38.08 dB after 4 / 8 / 12
  // iterations, weighted only 37.92 / 37.32 / 37.04, plain only 37.81 / 37.87 / 37.91).
  int weighted_iterations = 3;
  double max_value = 1.0;  // panel values are clamped to [0, max_value] (linear)
  // Fourier solver: Tikhonov weight per focal image. The system is singular at zero frequency
  // (every PSF passes it, so only the panels' sum is fixed) and nearly so at low frequencies,
  // where an unregularised solve puts large opposite values on the panels that the clamp then
  // destroys. 0.02 gave the best clamped result on content/eval (0.001: 27.6 dB, 0.02: 37.5 dB,
  // 0.1: 34.9 dB PSNR, 2L-0.6D at 1024x602).
  double fourier_regularization = 0.02;
};

// Empty status when the layout can be used, else an error naming the field.
core::Status validate(const Layout& layout);

// "2L-0.6D" style name: panels and volume.
std::string layout_name(const Layout& layout);

// Panel positions, near (largest D) first, equally spaced over the volume; one panel sits at
// the centre.
std::vector<double> panel_positions_D(const Layout& layout);

// Focus distances of the focal stack the panels are decomposed from: every stack_spacing_D
// across the volume, near first, both ends included (the last step may be shorter).
std::vector<double> stack_focus_D(const Layout& layout);

// Distance between adjacent panels (d of equation 3); 0 for one panel.
double panel_spacing_D(const Layout& layout);

// The eye model the decomposition and the perceived images use: the pupil, and the angular
// resolution of the processing image.
optics::LensModel eye_model(const Layout& layout);

// The layout with its centre moved to vergence_D, clamped so it stays in the FTL range.
Layout centred_at(Layout layout, double vergence_D);

// Layout files (JSON, every field optional, unknown fields rejected), written atomically.
core::Result<Layout> load_layout(const std::filesystem::path& path);
core::Result<Layout> layout_from_json(const std::string& text, const std::string& source_name);
std::string layout_to_json(const Layout& layout);
core::Status save_layout(const std::filesystem::path& path, const Layout& layout);

// The stack at the given focus distances, each image interpolated linearly (in diopters)
// between the two source images around it. Errors if a distance lies outside the source's
// focus range (beyond 1e-6 D) or the source images differ in shape.
core::Result<image::FocalStack> resample_stack(const image::FocalStack& source,
                                               const std::vector<double>& focus_D);

}  // namespace mrfs::display
