#include <cmath>
#include <numeric>

#include <gtest/gtest.h>

#include "engine/optics/diopter.h"
#include "engine/optics/lens.h"
#include "engine/optics/perceived.h"
#include "engine/optics/psf.h"

namespace mrfs::optics {
namespace {

TEST(Diopter, ConvertsBothWaysWithInfinity) {
  EXPECT_DOUBLE_EQ(metres_to_diopters(0.25), 4.0);
  EXPECT_DOUBLE_EQ(diopters_to_metres(0.5), 2.0);
  EXPECT_DOUBLE_EQ(metres_to_diopters(INFINITY), 0.0);
  EXPECT_TRUE(std::isinf(diopters_to_metres(0.0)));
  EXPECT_DOUBLE_EQ(defocus_D(1.5, 0.9), 0.6);
}

TEST(Lens, FocalLengthInPixels) {
  // 602 px over 30 deg: 301 / tan(15 deg) = 301 / 0.2679492 = 1123.3473 px.
  const LensModel lens{0.004, 30.0, 602};
  EXPECT_NEAR(lens.focal_length_px(), 1123.3473, 1e-3);
  // 90 deg over 100 px: 50 / tan(45 deg) = 50 px.
  EXPECT_NEAR((LensModel{0.004, 90.0, 100}.focal_length_px()), 50.0, 1e-9);
}

TEST(Lens, CircleOfConfusionMatchesHandComputedValues) {
  const LensModel eye{0.004, 30.0, 602};  // 4 mm pupil
  // Focused at 1 D, object at 2 D: 1123.3473 px * 0.004 m * 1 D = 4.49339 px.
  EXPECT_NEAR(coc_diameter_px(eye, 1.0, 2.0), 4.49339, 1e-4);
  // Symmetric in the dioptric difference, zero in focus.
  EXPECT_NEAR(coc_diameter_px(eye, 2.0, 1.0), 4.49339, 1e-4);
  EXPECT_DOUBLE_EQ(coc_diameter_px(eye, 1.7, 1.7), 0.0);
  // A 3.3 mm camera aperture, 0.67 D focus, object at infinity, 1024x602 processing.
  const LensModel camera{0.0033, 30.0, 602};
  EXPECT_NEAR(coc_diameter_px(camera, 0.67, 0.0), 1123.3473 * 0.0033 * 0.67, 1e-3);
}

TEST(Psf, DiskIsNormalisedSymmetricAndSizedByItsDiameter) {
  EXPECT_EQ(disk_psf(0.5).weights, std::vector<float>{1.0f});
  const Kernel k = disk_psf(7.0);
  EXPECT_EQ(k.radius, 3);
  EXPECT_NEAR(std::accumulate(k.weights.begin(), k.weights.end(), 0.0), 1.0, 1e-6);
  for (int y = -3; y <= 3; ++y)
    for (int x = -3; x <= 3; ++x) {
      EXPECT_FLOAT_EQ(k.at(x, y), k.at(-x, y));
      EXPECT_FLOAT_EQ(k.at(x, y), k.at(y, x));
    }
  // Centre fully inside; the far corner (distance > 3.5 + 0.71) fully outside.
  EXPECT_FLOAT_EQ(k.at(3, 3), 0.0f);
  // Interior texels are equal and carry weight 1 / (pi r^2) of the normalised disk.
  EXPECT_NEAR(k.at(0, 0), 1.0 / (M_PI * 3.5 * 3.5), 0.01 / (M_PI * 3.5 * 3.5) * 3);
}

TEST(Psf, GaussianMatchesFormula) {
  const Kernel k = gaussian_psf(1.0);
  EXPECT_EQ(k.radius, 3);
  EXPECT_NEAR(std::accumulate(k.weights.begin(), k.weights.end(), 0.0), 1.0, 1e-6);
  EXPECT_NEAR(k.at(1, 0) / k.at(0, 0), std::exp(-0.5), 1e-6);
  EXPECT_NEAR(k.at(1, 1) / k.at(0, 0), std::exp(-1.0), 1e-6);
}

TEST(Psf, ConvolvedKernelsComposeLikeTwoBlurs) {
  const Kernel a = disk_psf(3.0), b = disk_psf(5.0);
  const Kernel ab = convolve(a, b);
  EXPECT_EQ(ab.radius, a.radius + b.radius);
  EXPECT_NEAR(std::accumulate(ab.weights.begin(), ab.weights.end(), 0.0), 1.0, 1e-5);
  // A single bright pixel far from the borders: blurring twice equals one blur with a * b.
  const PixelGrid grid{15, 15, 1};
  std::vector<float> impulse(grid.size(), 0.0f), once(grid.size(), 0.0f), twice(grid.size(), 0.0f),
      direct(grid.size(), 0.0f);
  impulse[7 * 15 + 7] = 1.0f;
  convolve_add(impulse, grid, a, 1.0f, once);
  convolve_add(once, grid, b, 1.0f, twice);
  convolve_add(impulse, grid, ab, 1.0f, direct);
  for (size_t i = 0; i < grid.size(); ++i) EXPECT_NEAR(twice[i], direct[i], 1e-6);
  EXPECT_NEAR(direct[7 * 15 + 7 + 2], ab.at(2, 0), 1e-7);
}

TEST(Psf, ConvolutionRepeatsTheEdgePixels) {
  // A 3x1 box over a 4x1 row [1 2 3 4] with scale 2: edges see their own value twice.
  const PixelGrid grid{4, 1, 1};
  Kernel box;
  box.radius = 1;
  box.weights = {0, 0, 0, 1.0f / 3, 1.0f / 3, 1.0f / 3, 0, 0, 0};
  std::vector<float> src{1, 2, 3, 4}, dst{10, 0, 0, 0};
  convolve_add(src, grid, box, 2.0f, dst);
  EXPECT_NEAR(dst[0], 10 + 2.0 * (1 + 1 + 2) / 3, 1e-6);
  EXPECT_NEAR(dst[1], 2.0 * (1 + 2 + 3) / 3, 1e-6);
  EXPECT_NEAR(dst[3], 2.0 * (3 + 4 + 4) / 3, 1e-6);
}

TEST(Perceived, EyeSeesTheInFocusPanelSharpAndTheOtherBlurred) {
  // 4 mm pupil, 1000 px per radian: a panel 2 D off focus blurs into an 8 px disk.
  LensModel eye;
  eye.aperture_m = 0.004;
  eye.fov_y_deg = 2.0 * std::atan(0.5 * 100 / 1000.0) * 180.0 / M_PI;
  eye.height_px = 100;
  EXPECT_NEAR(coc_diameter_px(eye, 1.0, 3.0), 8.0, 1e-9);
  EXPECT_EQ(eye_psf(eye, 1.0, 3.0).radius, disk_psf(8.0).radius);
  const PixelGrid grid{21, 21, 1};
  std::vector<float> near_panel(grid.size(), 0.0f), far_panel(grid.size(), 0.0f);
  near_panel[10 * 21 + 10] = 1.0f;  // a dot on the panel at 3 D
  far_panel[10 * 21 + 10] = 0.5f;   // a dimmer dot on the panel at 1 D
  const std::span<const float> panels[2] = {near_panel, far_panel};
  const double panel_D[2] = {3.0, 1.0};
  std::vector<float> seen(grid.size());
  perceive(panels, panel_D, grid, eye, 1.0, seen);
  // Focused at 1 D: the far dot stays a point; the near dot spreads over the 8 px disk.
  const Kernel blur = disk_psf(8.0);
  EXPECT_NEAR(seen[10 * 21 + 10], 0.5 + blur.at(0, 0), 1e-6);
  EXPECT_NEAR(seen[10 * 21 + 13], blur.at(3, 0), 1e-6);
  EXPECT_NEAR(std::accumulate(seen.begin(), seen.end(), 0.0), 1.5, 1e-5);
}

}  // namespace
}  // namespace mrfs::optics
