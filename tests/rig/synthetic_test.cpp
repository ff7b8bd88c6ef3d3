#include <gtest/gtest.h>

#include "runtime/rig/synthetic_capture.h"
#include "tests/support/test_support.h"

namespace mrfs::rig {
namespace {

std::filesystem::path scene() {
  return test::source_dir() / "content/synthetic/moving_desk.mrscene";
}

SyntheticOptions small(int exposure_samples) {
  SyntheticOptions o;
  o.schedule.focus_D = {3.0, 0.7};
  o.width = 128;
  o.height = 76;
  o.accum_grid = 2;
  o.exposure_samples = exposure_samples;
  return o;
}

double mean_difference(const image::Image& a, const image::Image& b) {
  double d = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) d += std::abs(a.pixels[i] - b.pixels[i]);
  return d / double(a.pixels.size());
}

TEST(SyntheticCapture, ExposureSamplesBlurMotionAroundTheMiddleInstant) {
  std::vector<Frame> frames[2];
  std::optional<GroundTruth> truth;
  for (int run = 0; run < 2; ++run) {
    auto source = SyntheticCapture::create(test::gpu_context(), scene(), small(run == 0 ? 1 : 6));
    ASSERT_TRUE(source) << source.error().message;
    ASSERT_TRUE(source.value()->start());
    for (int k = 0; k < 3; ++k) {
      auto f = source.value()->next_frame(std::chrono::milliseconds(0));
      ASSERT_TRUE(f && f.value()) << (f ? "" : f.error().message);
      frames[run].push_back(std::move(*f.value()));
      if (k == 1 && run == 0) truth = source.value()->take_ground_truth();
    }
    // Run 0 took stack 0's truth: nothing more until stack 1 completes. Run 1 did not.
    EXPECT_EQ(source.value()->take_ground_truth().has_value(), run == 1);
  }
  ASSERT_TRUE(truth);
  EXPECT_EQ(truth->first_frame, 0u);
  // One instant: frame 1 is the ground truth's image. Six instants over the 10 ms exposure:
  // close to it (the same middle), but blurred by the motion; far less than 33 ms of motion.
  const double same = mean_difference(frames[0][1].image, truth->images.images[1]);
  const double blurred = mean_difference(frames[1][1].image, truth->images.images[1]);
  const double next = mean_difference(frames[0][2].image, frames[0][1].image);
  EXPECT_LT(same, 1e-6);
  EXPECT_GT(blurred, 1e-5);
  EXPECT_LT(blurred, 0.5 * next);
  test::expect_no_validation_errors();
}

TEST(SyntheticCapture, BadScenesAndOptionsAreErrors) {
  auto missing = SyntheticCapture::create(test::gpu_context(), "/nonexistent.mrscene", small(1));
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("/nonexistent.mrscene"), std::string::npos);
  SyntheticOptions o = small(1);
  o.accum_grid = 0;
  EXPECT_FALSE(SyntheticCapture::create(test::gpu_context(), scene(), o));
  o = small(1);
  o.schedule.exposure_ms = 50;  // longer than the frame period
  auto bad = SyntheticCapture::create(test::gpu_context(), scene(), o);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("exposure_ms"), std::string::npos);
}

}  // namespace
}  // namespace mrfs::rig
