#include <cmath>
#include <numeric>

#include <gtest/gtest.h>

#include "engine/optics/diopter.h"
#include "engine/optics/lens.h"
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

}  // namespace
}  // namespace mrfs::optics
