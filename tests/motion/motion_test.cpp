#include <algorithm>
#include <cmath>
#include <utility>

#include <gtest/gtest.h>

#include "runtime/motion/compensator.h"
#include "runtime/motion/motion_kernels.h"
#include "runtime/motion/opencv_flow.h"
#include "tests/motion/motion_reference.h"
#include "tests/support/test_support.h"

namespace mrfs::motion {
namespace {

MotionKernels& kernels() {
  static std::unique_ptr<MotionKernels> k = [] {
    auto r = MotionKernels::create(test::gpu_context());
    EXPECT_TRUE(r) << r.error().message;
    return r ? std::move(r.value()) : nullptr;
  }();
  return *k;
}

// Fraction of interior pixels (a margin of `margin`) whose flow is (dx, dy) within tol.
double fraction_at(const FlowField& f, float dx, float dy, int margin, float tol = 0.01f) {
  int hit = 0, n = 0;
  for (int y = margin; y < f.height - margin; ++y)
    for (int x = margin; x < f.width - margin; ++x, ++n)
      hit += std::abs(f.at(x, y, 0) - dx) <= tol && std::abs(f.at(x, y, 1) - dy) <= tol;
  return double(hit) / double(n);
}

// A search sized for the 64x40 test images.
PatchMatchOptions short_search(int patch_size) {
  PatchMatchOptions o;
  o.patch_size = patch_size;
  o.jump_steps = 10;
  o.search_radius = 8;
  return o;
}

// Fraction of pixels whose vectors in two fields agree within 1e-3.
double fraction_alike(const FlowField& f, const FlowField& g) {
  size_t same = 0;
  for (size_t i = 0; i < f.pixels.size(); i += 2)
    same += std::abs(f.pixels[i] - g.pixels[i]) < 1e-3f &&
            std::abs(f.pixels[i + 1] - g.pixels[i + 1]) < 1e-3f;
  return double(same) / double(f.pixels.size() / 2);
}

TEST(PatchMatch, GpuMatchesTheCpuReferenceAndFindsTheShift) {
  const image::Image a = test::textured(64, 40);
  const image::Image b = test::textured(64, 40, 3, -2);  // content moved by (3, -2)
  PatchMatchOptions o = short_search(7);
  auto gpu = kernels().patchmatch(a, b, o);
  ASSERT_TRUE(gpu) << gpu.error().message;
  const FlowField cpu = test::reference_patchmatch(a, b, o);
  // The same field, but for a few near-ties that float rounding may decide either way.
  EXPECT_GE(fraction_alike(gpu.value(), cpu), 0.99);
  EXPECT_GE(fraction_at(gpu.value(), 3, -2, 4, 0.05f), 0.97);
  // A half-pixel shift: the subpixel step finds it; without it the field stays integer.
  const image::Image half = test::textured(64, 40, 1.5f, 0.5f);
  auto sub = kernels().patchmatch(a, half, o);
  ASSERT_TRUE(sub);
  EXPECT_GE(fraction_at(sub.value(), 1.5f, 0.5f, 4, 0.15f), 0.9);
  o.subpixel = false;
  auto integer = kernels().patchmatch(a, half, o);
  ASSERT_TRUE(integer);
  for (float v : integer.value().pixels) ASSERT_EQ(v, std::round(v));
  const FlowField cpu_integer = test::reference_patchmatch(a, half, o);
  size_t same = 0;
  for (size_t i = 0; i < cpu_integer.pixels.size(); ++i)
    same += integer.value().pixels[i] == cpu_integer.pixels[i];
  EXPECT_GE(double(same) / double(cpu_integer.pixels.size()), 0.99);
  test::expect_no_validation_errors();
}

// A sparse patch (every second row and column of a 9x9 window, on the 64 px level only): the
// GPU compares the samples the reference does, and the shift is still found.
TEST(PatchMatch, SparsePatchMatchesTheCpuReferenceAndFindsTheShift) {
  const image::Image a = test::textured(64, 40);
  const image::Image b = test::textured(64, 40, -2, 3);
  PatchMatchOptions o = short_search(9);
  o.patch_stride = 2;
  o.sparse_min_width = 64;  // this level, not the coarser ones
  auto gpu = kernels().patchmatch(a, b, o);
  ASSERT_TRUE(gpu) << gpu.error().message;
  const FlowField cpu = test::reference_patchmatch(a, b, o);
  EXPECT_GE(fraction_alike(gpu.value(), cpu), 0.99);
  EXPECT_GE(fraction_at(gpu.value(), -2, 3, 4, 0.05f), 0.9);
  // Dense and sparse differ: the stride reaches the kernel, on wide enough levels only.
  EXPECT_EQ(patch_stride_at(o, 64), 2);
  EXPECT_EQ(patch_stride_at(o, 32), 1);
  o.patch_stride = 1;
  EXPECT_NE(test::reference_patchmatch(a, b, o).pixels, cpu.pixels);
  test::expect_no_validation_errors();
}

// One MotionKernels serves several patches and sizes: each patch has its own pipeline, and a
// new size rebinds the pipelines built before it to the new buffers.
TEST(PatchMatch, OneKernelServesPatchesAndSizesInTurn) {
  struct Case {
    int width, height, patch_size, stride;
  };
  for (const Case c : {Case{64, 40, 7, 1}, Case{48, 30, 9, 2}, Case{64, 40, 7, 1},
                       Case{48, 30, 7, 1}}) {
    SCOPED_TRACE(std::to_string(c.width) + "x" + std::to_string(c.height) + " patch " +
                 std::to_string(c.patch_size));
    const image::Image a = test::textured(c.width, c.height);
    const image::Image b = test::textured(c.width, c.height, 2, -1);
    PatchMatchOptions o = short_search(c.patch_size);
    o.patch_stride = c.stride;
    o.sparse_min_width = 32;
    auto gpu = kernels().patchmatch(a, b, o);
    ASSERT_TRUE(gpu) << gpu.error().message;
    EXPECT_GE(fraction_alike(gpu.value(), test::reference_patchmatch(a, b, o)), 0.99);
  }
  test::expect_no_validation_errors();
}

TEST(PatchMatch, PatchStrideIsChecked) {
  PatchMatchOptions o;
  for (int stride : {0, 17}) {
    o.patch_stride = stride;
    auto s = validate(o);
    ASSERT_FALSE(s) << stride;
    EXPECT_NE(s.error().message.find("patch_stride"), std::string::npos);
  }
  o.patch_stride = 16;
  EXPECT_TRUE(validate(o));
}

TEST(PatchMatch, PyramidLevelsHalveTheLumaAndDoubleTheOffsets) {
  PatchMatchOptions o;
  const auto sizes = pyramid_sizes(o, 256, 150);
  ASSERT_EQ(sizes.size(), 4u);  // halved while the larger side is at least 64
  EXPECT_EQ(sizes[1], std::make_pair(128, 75));
  EXPECT_EQ(sizes[3], std::make_pair(32, 19));
  o.max_levels = 1;
  EXPECT_EQ(pyramid_sizes(o, 256, 150).size(), 1u);
  // 3x3 -> 2x2: the last row and column pair with themselves.
  const std::vector<float> half = half_size_luma({0, 1, 2, 3, 4, 5, 6, 7, 8}, 3, 3);
  ASSERT_EQ(half.size(), 4u);
  EXPECT_FLOAT_EQ(half[0], 2.0f);  // (0 + 1 + 3 + 4) / 4
  EXPECT_FLOAT_EQ(half[1], 3.5f);  // (2 + 2 + 5 + 5) / 4
  EXPECT_FLOAT_EQ(half[3], 8.0f);
  FlowField coarse(2, 2, 2);
  coarse.at(1, 0, 0) = 3;
  coarse.at(1, 0, 1) = -1;
  const FlowField fine = upsample_offsets(coarse, 3, 3);
  EXPECT_EQ(fine.at(2, 1, 0), 6.0f);
  EXPECT_EQ(fine.at(2, 1, 1), -2.0f);
  EXPECT_EQ(fine.at(1, 1, 0), 0.0f);
}

// A copy blurred by three passes of a (2r+1) box in x and in y (close to a Gaussian).
image::Image box_blurred(const image::Image& img, int r) {
  image::Image out = img;
  for (int pass = 0; pass < 6; ++pass) {
    const image::Image in = out;
    const bool horizontal = pass % 2 == 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x)
        for (int c = 0; c < img.channels; ++c) {
          float sum = 0;
          for (int k = -r; k <= r; ++k)
            sum += horizontal ? in.at(std::clamp(x + k, 0, img.width - 1), y, c)
                              : in.at(x, std::clamp(y + k, 0, img.height - 1), c);
          out.at(x, y, c) = sum / float(2 * r + 1);
        }
  }
  return out;
}

TEST(PatchMatch, FindsTheMotionBetweenASharpAndABlurredImage) {
  // The two images of a pair are focused differently: one is the other's content moved by
  // (3, -2) and defocused. Worst is a blurred current image matched into a sharp one: each
  // blurred patch can find a sharp one that imitates it better than the same scene point.
  const image::Image sharp = test::textured(96, 56);
  const image::Image blurred = box_blurred(test::textured(96, 56, 3, -2), 1);
  auto to_blurred = kernels().patchmatch(sharp, blurred, PatchMatchOptions{});
  ASSERT_TRUE(to_blurred) << to_blurred.error().message;
  EXPECT_GE(fraction_at(to_blurred.value(), 3, -2, 8, 0.5f), 0.9);
  auto to_sharp = kernels().patchmatch(blurred, sharp, PatchMatchOptions{});
  ASSERT_TRUE(to_sharp);
  EXPECT_GE(fraction_at(to_sharp.value(), -3, 2, 8, 0.5f), 0.95);
  // A single level with 9x9 patches (the paper's setting) follows the blur instead.
  PatchMatchOptions single;
  single.max_levels = 1;
  single.patch_size = 9;
  auto single_to_sharp = kernels().patchmatch(blurred, sharp, single);
  ASSERT_TRUE(single_to_sharp);
  EXPECT_LT(fraction_at(single_to_sharp.value(), -3, 2, 8, 0.5f), 0.75);
  test::expect_no_validation_errors();
}

TEST(AffineRegistration, RecoversAKnownScaleAndShift) {
  // What the keyboard check removes from a real sweep: focus breathing, a scale change of a few
  // per cent about the centre, plus a small shift.
  const image::Image reference = test::textured(96, 56);
  const double s = 1 / 0.97, cx = 48, cy = 28;
  const Affine truth = {s, 0, cx - s * cx + 0.6, 0, s, cy - s * cy - 0.4};
  const image::Image moving =
      warp_affine(reference, {1 / s, 0, cx - cx / s - 0.6 / s, 0, 1 / s, cy - cy / s + 0.4 / s});
  auto a = register_affine(moving, reference);
  ASSERT_TRUE(a) << a.error().message;
  for (size_t i : {0u, 1u, 3u, 4u}) EXPECT_NEAR(a.value()[i], truth[i], 2e-3) << i;
  for (size_t i : {2u, 5u}) EXPECT_NEAR(a.value()[i], truth[i], 0.1) << i;
  EXPECT_FALSE(register_affine(moving, test::textured(40, 20)));
}

TEST(PatchMatch, ZeroMotionStaysZero) {
  const image::Image a = test::textured(40, 24);
  auto f = kernels().patchmatch(a, a, PatchMatchOptions{});
  ASSERT_TRUE(f);
  EXPECT_EQ(fraction_at(f.value(), 0, 0, 0), 1.0);
}

TEST(FlowKernels, ConcatenationAndRemapMatchTheReferences) {
  const int w = 37, h = 23;
  FlowField ab(w, h, 2), bc(w, h, 2);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      ab.at(x, y, 0) = 1.5f + 0.3f * std::sin(0.3f * float(y));
      ab.at(x, y, 1) = -0.7f + 0.2f * std::cos(0.2f * float(x));
      bc.at(x, y, 0) = 0.25f * float(x % 5) - 0.5f;
      bc.at(x, y, 1) = 40.0f * (x == 3);  // points far outside: clamped, marked
    }
  auto ac = kernels().concatenate(ab, bc);
  ASSERT_TRUE(ac) << ac.error().message;
  const FlowField ref = test::reference_concatenate(ab, bc);
  for (size_t i = 0; i < ref.pixels.size(); ++i)
    ASSERT_NEAR(ac.value().pixels[i], ref.pixels[i], 1e-4) << i;
  const image::Image src = test::textured(w, h);
  auto moved = kernels().remap(src, bc);
  ASSERT_TRUE(moved) << moved.error().message;
  const image::Image expected = test::reference_remap(src, bc);
  for (size_t i = 0; i < expected.pixels.size(); ++i)
    ASSERT_NEAR(moved.value().pixels[i], expected.pixels[i], 1e-5) << i;
  EXPECT_EQ(moved.value().at(3, 0, 3), 0.0f);  // sampled outside: invalid
  EXPECT_EQ(moved.value().at(4, 0, 3), 1.0f);
  test::expect_no_validation_errors();
}

TEST(FlowKernels, BadInputIsAnError) {
  const image::Image a = test::textured(16, 12), small = test::textured(8, 6);
  auto sizes = kernels().patchmatch(a, small, PatchMatchOptions{});
  ASSERT_FALSE(sizes);
  EXPECT_NE(sizes.error().message.find("different sizes"), std::string::npos);
  image::Image nan = a;
  nan.pixels[5] = std::nanf("");
  auto bad = kernels().patchmatch(a, nan, PatchMatchOptions{});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("NaN"), std::string::npos);
  PatchMatchOptions even;
  even.patch_size = 8;
  EXPECT_FALSE(kernels().patchmatch(a, a, even));
  FlowField inf = zero_flow(16, 12);
  inf.pixels[3] = INFINITY;
  EXPECT_FALSE(kernels().remap(a, inf));
  EXPECT_FALSE(MotionCompensator::create(&kernels(), 1, {}));
}

TEST(OpenCvFlow, BothFindTheShift) {
  const image::Image a = test::textured(96, 64);
  const image::Image b = test::textured(96, 64, 2, 1);
  for (OpenCvFlow m : {OpenCvFlow::dis, OpenCvFlow::farneback}) {
    auto f = opencv_flow(a, b, m);
    ASSERT_TRUE(f) << f.error().message;
    EXPECT_GE(fraction_at(f.value(), 2, 1, 12, 0.5f), 0.8) << int(m);
  }
}

// A textured scene panning by (1.5, 0.5) px per frame, captured in alternating sweeps over
// 3 focus indices (no blur here: the geometry is what is compensated).
image::Image pan_frame(int t) {
  return test::textured(72, 48, 1.5f * float(t), 0.5f * float(t));
}

double interior_error(const image::Image& a, const image::Image& b, int margin) {
  double sum = 0;
  int n = 0;
  for (int y = margin; y < a.height - margin; ++y)
    for (int x = margin; x < a.width - margin; ++x)
      for (int c = 0; c < 3; ++c, ++n) sum += std::abs(a.at(x, y, c) - b.at(x, y, c));
  return sum / n;
}

TEST(MotionCompensator, AlignsEveryFocusToTheCurrentFrame) {
  const size_t order[] = {0, 1, 2, 2, 1, 0, 0, 1, 2};
  for (FlowMethod method : {FlowMethod::none, FlowMethod::patchmatch, FlowMethod::dis}) {
    CompensatorOptions o;
    o.method = method;
    auto comp = MotionCompensator::create(&kernels(), 3, o);
    ASSERT_TRUE(comp);
    std::optional<CompensatedStack> last;
    for (int t = 0; t < 9; ++t) {
      auto r = comp.value()->push(pan_frame(t), order[t], 3.0 - double(order[t]));
      ASSERT_TRUE(r) << r.error().message;
      EXPECT_EQ(r.value().has_value(), t >= 2) << t;
      // Two flows for the middle focus (predecessor and same focus), one at the ends, where
      // the same-focus image is the predecessor; none without compensation. A concatenation for
      // each other focus whose latest image is not the predecessor: one, or two where the sweep
      // turns (the predecessor has the current focus).
      if (r.value() && method != FlowMethod::none && t >= 5) {
        EXPECT_EQ(r.value()->timings.flows, order[t] == 1 ? 2 : 1) << t;
        EXPECT_EQ(r.value()->timings.concatenations, order[t] == order[t - 1] ? 2 : 1) << t;
      }
      if (r.value()) last = std::move(r.value());
    }
    ASSERT_TRUE(last);
    // Frame 8 (focus 2) is current; focus 1 is frame 7, focus 0 frame 6.
    EXPECT_EQ(last->age, (std::vector<int>{2, 1, 0}));
    const image::Image now = pan_frame(8);
    const double error = interior_error(last->stack.images[0], now, 10);
    std::printf("%s: interior error %.4f\n", flow_method_name(method), error);
    if (method == FlowMethod::none) {
      EXPECT_GT(error, 0.05);
    } else {
      EXPECT_LT(error, 0.02) << flow_method_name(method);
      EXPECT_GT(last->timings.flows, 0);
    }
  }
  test::expect_no_validation_errors();
}

TEST(MotionCompensator, RejectsFramesThatDoNotFit) {
  auto comp = MotionCompensator::create(&kernels(), 2, {});
  ASSERT_TRUE(comp);
  ASSERT_TRUE(comp.value()->push(test::textured(32, 20), 0, 2.0));
  auto other = comp.value()->push(test::textured(16, 20), 1, 1.0);
  ASSERT_FALSE(other);
  EXPECT_NE(other.error().message.find("after frames of 32x20"), std::string::npos);
  EXPECT_FALSE(comp.value()->push(test::textured(32, 20), 2, 1.0));  // no focus index 2
}

}  // namespace
}  // namespace mrfs::motion
