#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/image/metrics.h"
#include "engine/image/png_io.h"
#include "tests/support/test_support.h"

namespace mrfs::image {
namespace {

image::Image load(const std::string& name) {
  auto img = read_png(test::shared_data_dir() / "focalstack-keyboard" / name, PngEncoding::raw);
  EXPECT_TRUE(img) << img.error().message;
  return img ? std::move(img.value()) : Image();
}

// Reference values from tests/image/make_skimage_reference.py (scikit-image 0.19,
// gaussian_weights=True, sigma=1.5, use_sample_covariance=False).
TEST(Metrics, AgreeWithScikitImageOnTheKeyboardSweep) {
  auto text = core::read_text_file(test::source_dir() / "tests/image/skimage_reference.json");
  ASSERT_TRUE(text);
  const auto reference = nlohmann::json::parse(text.value());
  ASSERT_EQ(reference.size(), 3u);
  for (const auto& r : reference) {
    const Image a = load(r["a"]), b = load(r["b"]);
    ASSERT_FALSE(a.empty());
    EXPECT_NEAR(psnr(a, b, 1.0), r["psnr"].get<double>(), 1e-3) << r["a"] << " vs " << r["b"];
    EXPECT_NEAR(ssim(a, b, 1.0), r["ssim"].get<double>(), 1e-3) << r["a"] << " vs " << r["b"];
  }
}

TEST(Metrics, IdenticalImagesAndKnownNoise) {
  Image a(32, 24, 3, 0.5f);
  EXPECT_TRUE(std::isinf(psnr(a, a, 1.0)));
  EXPECT_NEAR(ssim(a, a, 1.0), 1.0, 1e-12);
  Image b = a;
  for (size_t i = 0; i < b.pixels.size(); ++i) b.pixels[i] += (i % 2 ? 0.1f : -0.1f);
  // MSE = 0.01 -> PSNR = 20 dB.
  EXPECT_NEAR(psnr(a, b, 1.0), 20.0, 1e-4);
  EXPECT_LT(ssim(a, b, 1.0), 1.0);
}

TEST(Metrics, IgnoreAlphaAndScaleWithDataRange) {
  Image a(20, 20, 4, 0.2f), b(20, 20, 4, 0.2f);
  for (size_t i = 3; i < b.pixels.size(); i += 4) b.pixels[i] = 0.9f;
  EXPECT_TRUE(std::isinf(psnr(a, b, 1.0)));
  Image c = a;
  c.at(3, 3, 0) = 0.7f;
  Image a255 = a, c255 = c;
  for (float& v : a255.pixels) v *= 255.0f;
  for (float& v : c255.pixels) v *= 255.0f;
  EXPECT_NEAR(psnr(a, c, 1.0), psnr(a255, c255, 255.0), 1e-4);
  EXPECT_NEAR(ssim(a, c, 1.0), ssim(a255, c255, 255.0), 1e-6);
}

}  // namespace
}  // namespace mrfs::image
