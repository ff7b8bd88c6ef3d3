#include <cmath>
#include <fstream>
#include <numeric>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/image/metrics.h"
#include "runtime/display/decomposer.h"
#include "runtime/display/layer_kernels.h"
#include "runtime/display/layout.h"
#include "tests/display/decomposition_reference.h"
#include "tests/support/test_support.h"

namespace mrfs::display {
namespace {

// 128x76 with a narrow field of view, so that the eye's defocus blur spans a few pixels
// (about 2.4 px per 0.1 D... see test_layout) as it does at full size.
Layout test_layout(int panels, double volume_D) {
  Layout l;
  l.panels = panels;
  l.volume_D = volume_D;
  l.center_D = 2.0;
  l.processing_width_px = 128;
  l.processing_height_px = 76;
  l.fov_x_deg = 5.0;
  l.fov_y_deg = 3.0;
  return l;
}

// Smooth random RGB texture in [lo, hi].
image::Image texture(int w, int h, uint32_t seed, float lo, float hi) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  image::Image coarse(w / 4 + 1, h / 4 + 1, 3);
  for (float& v : coarse.pixels) v = u(rng);
  image::Image fine = image::resize_bilinear(coarse, w, h);
  for (int y = 0; y < h; ++y)  // a few sharp edges too
    for (int x = 0; x < w; ++x)
      if ((x / 9 + y / 7) % 5 == 0) fine.at(x, y, seed % 3) = hi;
  return fine;
}

// The focal stack an eye would see on known panels: a target that a decomposition can meet.
image::FocalStack consistent_target(const Layout& l, const std::vector<image::Image>& panels) {
  PanelImages p;
  p.images = panels;
  p.panel_D = panel_positions_D(l);
  image::FocalStack stack;
  for (double f : stack_focus_D(l)) {
    stack.images.push_back(perceive(p, l, f));
    stack.focus_D.push_back(f);
  }
  return stack;
}

image::FocalStack textured_target(const Layout& l) {
  std::vector<image::Image> panels;
  for (int k = 0; k < l.panels; ++k)
    panels.push_back(texture(l.processing_width_px, l.processing_height_px, 11 + k, 0.05f, 0.45f));
  return consistent_target(l, panels);
}

double max_difference(const image::Image& a, const image::Image& b) {
  double m = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i)
    m = std::max(m, double(std::abs(a.pixels[i] - b.pixels[i])));
  return m;
}

// Mean PSNR of the perceived stack against the target.
double perceived_psnr(const PanelImages& p, const Layout& l, const image::FocalStack& target) {
  double sum = 0;
  for (size_t i = 0; i < target.size(); ++i) {
    image::Image t(target.images[i].width, target.images[i].height, 3);
    for (size_t q = 0; q < t.pixels.size(); ++q) t.pixels[q] = target.images[i].pixels[q];
    sum += image::psnr(perceive(p, l, target.focus_D[i]), t, 1.0);
  }
  return sum / double(target.size());
}

TEST(DisplayLayout, PanelsAndFocalStackSpanTheVolume) {
  Layout l = test_layout(2, 0.6);
  EXPECT_EQ(layout_name(l), "2L-0.6D");
  ASSERT_EQ(panel_positions_D(l).size(), 2u);
  EXPECT_NEAR(panel_positions_D(l)[0], 2.3, 1e-12);
  EXPECT_NEAR(panel_positions_D(l)[1], 1.7, 1e-12);
  const auto focus = stack_focus_D(l);
  ASSERT_EQ(focus.size(), 7u);
  EXPECT_NEAR(focus.front(), 2.3, 1e-12);
  EXPECT_NEAR(focus[3], 2.0, 1e-12);
  EXPECT_NEAR(focus.back(), 1.7, 1e-12);
  l.volume_D = double(0.6f);  // as a scene component's float field gives it
  l.stack_spacing_D = double(0.1f);
  EXPECT_EQ(stack_focus_D(l).size(), 7u);
  l = test_layout(3, 1.2);
  EXPECT_EQ(stack_focus_D(l).size(), 13u);
  EXPECT_NEAR(panel_positions_D(l)[1], 2.0, 1e-12);
  EXPECT_NEAR(panel_spacing_D(l), 0.6, 1e-12);
  l = test_layout(1, 0.0);
  EXPECT_EQ(layout_name(l), "varifocal");
  EXPECT_EQ(stack_focus_D(l), (std::vector<double>{2.0}));
  // The centre follows vergence but stays where the FTL can put it.
  EXPECT_DOUBLE_EQ(centred_at(test_layout(2, 0.6), 3.1).center_D, 3.1);
  EXPECT_DOUBLE_EQ(centred_at(test_layout(2, 0.6), 9.0).center_D, 4.0);
  EXPECT_DOUBLE_EQ(centred_at(test_layout(2, 0.6), 0.1).center_D, 0.67);
}

TEST(DisplayLayout, RejectsLayoutsTheHardwareCannotShow) {
  auto message = [](Layout l) { return validate(l).error().message; };
  EXPECT_TRUE(validate(test_layout(3, 1.2)));
  Layout l = test_layout(0, 0.6);
  EXPECT_NE(message(l).find("panels is 0"), std::string::npos);
  l = test_layout(2, 3.5);
  EXPECT_NE(message(l).find("does not fit the FTL range"), std::string::npos);
  l = test_layout(2, 0.6);
  l.center_D = 5.0;
  EXPECT_NE(message(l).find("center_D 5 D lies outside"), std::string::npos);
  l = test_layout(2, 0.0);
  EXPECT_NE(message(l).find("volume_D must be > 0"), std::string::npos);
  l = test_layout(2, 0.6);
  l.iterations = 0;
  EXPECT_NE(message(l).find("at least one iteration"), std::string::npos);
}

// Every field of a layout file, given a value of the wrong JSON type, names the file and field.
TEST(DisplayLayout, AWrongTypeInAnyFieldNamesIt) {
  const auto good = nlohmann::json::parse(layout_to_json(Layout{}));
  int fields = 0;
  for (const auto& [key, value] : good.items()) {
    auto doc = good;
    doc[key] = value.is_string() ? nlohmann::json(5) : nlohmann::json("five");
    auto r = layout_from_json(doc.dump(), "l.json");
    ASSERT_FALSE(r) << key;
    EXPECT_NE(r.error().message.find("l.json: " + key), std::string::npos) << r.error().message;
    ++fields;
  }
  EXPECT_GE(fields, 10);
}

TEST(DisplayLayout, FilesRoundTripAndBadFilesNameTheField) {
  const auto dir = test::temp_dir();
  Layout l = test_layout(3, 1.2);
  l.solver = Solver::fourier;
  l.iterations = 2;
  ASSERT_TRUE(save_layout(dir / "l.json", l));
  auto back = load_layout(dir / "l.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(layout_to_json(back.value()), layout_to_json(l));
  EXPECT_NE(layout_from_json("{\"panels\": 2.5}", "x.json")
                .error()
                .message.find("x.json: panels must be an integer"),
            std::string::npos);
  EXPECT_NE(
      layout_from_json("{\"panel\": 2}", "x.json").error().message.find("unknown field 'panel'"),
      std::string::npos);
  EXPECT_NE(layout_from_json("{\"solver\": \"magic\"}", "x.json")
                .error()
                .message.find("unknown solver 'magic'"),
            std::string::npos);
  EXPECT_NE(layout_from_json("[1,", "x.json").error().message.find("not a JSON object"),
            std::string::npos);
  EXPECT_NE(layout_from_json("{\"volume_D\": 9}", "x.json").error().message.find("FTL range"),
            std::string::npos);
  EXPECT_FALSE(load_layout(dir / "missing.json"));
}

TEST(DisplayKernels, WeightsFollowEquationThreeAndNormaliseSart) {
  EXPECT_FLOAT_EQ(focal_image_weight(2.3, 2.3, 0.6), 1.0f);
  EXPECT_FLOAT_EQ(focal_image_weight(2.3, 2.0, 0.6), 0.5f);
  EXPECT_NEAR(focal_image_weight(2.3, 1.7, 0.6), 0.0f, 1e-6);
  EXPECT_FLOAT_EQ(focal_image_weight(2.3, 1.0, 0.6), 0.0f);
  EXPECT_FLOAT_EQ(focal_image_weight(2.0, 1.0, 0.0), 1.0f);  // one panel: every image counts
  const Layout l = test_layout(2, 0.6);
  const LayerKernels w = make_layer_kernels(l, true), plain = make_layer_kernels(l, false);
  // Near panel: weights 1, 5/6, ..., 0 over the 7 images; column sum 3.5, beta = 2 * 3.5.
  EXPECT_NEAR(w.inv_beta[0], 1.0 / 7.0, 1e-6);
  EXPECT_NEAR(plain.inv_beta[0], 1.0 / 14.0, 1e-6);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j) {
      const auto& c = w.panel_kernel(k, j).weights;
      EXPECT_NEAR(std::accumulate(c.begin(), c.end(), 0.0), 3.5, 1e-4);
    }
  // Weighting drops the images far from a panel, whose blur is widest: kernels get smaller.
  const Layout three = test_layout(3, 1.2);
  EXPECT_LT(make_layer_kernels(three, true).panel_kernel(0, 0).radius,
            make_layer_kernels(three, false).panel_kernel(0, 0).radius);
}

TEST(DisplayKernels, PrecomputedUpdateEqualsEquationTwoAwayFromBorders) {
  for (bool weighted : {true, false}) {
    const Layout l = test_layout(3, 1.2);
    const image::FocalStack target = textured_target(l);
    const LayerKernels k = make_layer_kernels(l, weighted);
    std::vector<image::Image> x;
    for (int j = 0; j < 3; ++j) x.push_back(texture(128, 76, 40 + j, 0.0f, 0.3f));
    const auto direct = test::reference_direct_step(target, k, x);
    const auto precomputed =
        test::reference_precomputed_step(test::reference_weighted_target(target, k), k, x);
    // Blurring twice differs from one blur with the convolved kernel only where the first blur
    // repeated edge pixels.
    int margin = 0;
    for (const auto& c : k.panel_kernels) margin = std::max(margin, c.radius);
    for (int j = 0; j < 3; ++j)
      for (int y = margin; y < 76 - margin; ++y)
        for (int xx = margin; xx < 128 - margin; ++xx)
          for (int c = 0; c < 3; ++c)
            ASSERT_NEAR(direct[size_t(j)].at(xx, y, c), precomputed[size_t(j)].at(xx, y, c), 1e-5)
                << "weighted " << weighted << " panel " << j << " at " << xx << "," << y;
  }
}

TEST(Decomposer, SartAndWeightedSartMatchTheCpuReference) {
  for (auto [panels, volume] : {std::pair{2, 0.6}, {3, 1.2}})
    for (Solver solver : {Solver::sart, Solver::weighted_sart}) {
      Layout l = test_layout(panels, volume);
      l.solver = solver;
      l.iterations = 3;
      l.max_value = 0.4;  // low enough that the clamp is exercised
      const image::FocalStack target = textured_target(l);
      auto d = Decomposer::create(test::gpu_context(), l);
      ASSERT_TRUE(d) << d.error().message;
      auto gpu = d.value()->decompose(target);
      ASSERT_TRUE(gpu) << gpu.error().message;
      const auto cpu = test::reference_sart(
          target, make_layer_kernels(l, solver == Solver::weighted_sart), 3, 0.4f);
      ASSERT_EQ(gpu.value().images.size(), size_t(panels));
      for (int j = 0; j < panels; ++j)
        EXPECT_LT(max_difference(gpu.value().images[size_t(j)], cpu[size_t(j)]), 2e-5)
            << layout_name(l) << " " << solver_name(solver) << " panel " << j;
      EXPECT_EQ(gpu.value().timings.iterations, 3);
      EXPECT_GT(gpu.value().timings.precompute_ms, 0.0);
      EXPECT_GT(gpu.value().timings.iterations_ms, 0.0);
    }
  test::expect_no_validation_errors();
}

TEST(Decomposer, WeightedThenPlainScheduleMatchesTheCpuReference) {
  Layout l = test_layout(3, 1.2);
  l.iterations = 4;
  l.weighted_iterations = 2;
  l.max_value = 0.4;
  const image::FocalStack target = textured_target(l);
  auto d = Decomposer::create(test::gpu_context(), l);
  ASSERT_TRUE(d) << d.error().message;
  auto gpu = d.value()->decompose(target);
  ASSERT_TRUE(gpu) << gpu.error().message;
  // Two weighted updates, then two plain ones against the plain target, each clamped.
  const LayerKernels w = make_layer_kernels(l, true), p = make_layer_kernels(l, false);
  std::vector<image::Image> x(3, image::Image(128, 76, 3));
  for (int it = 0; it < 4; ++it) {
    const LayerKernels& k = it < 2 ? w : p;
    x = test::reference_precomputed_step(test::reference_weighted_target(target, k), k, x);
    for (auto& panel : x)
      for (float& v : panel.pixels) v = std::clamp(v, 0.0f, 0.4f);
  }
  for (int j = 0; j < 3; ++j)
    EXPECT_LT(max_difference(gpu.value().images[size_t(j)], x[size_t(j)]), 2e-5) << j;
  EXPECT_EQ(gpu.value().timings.iterations, 4);
  test::expect_no_validation_errors();
}

// Kernels too wide for the passes' uniform buffer (64 KiB) are read from a storage buffer: the
// result is the same.
TEST(Decomposer, KernelsTooWideForAUniformBufferMatchTheCpuReference) {
  Layout l = test_layout(2, 0.6);
  l.processing_width_px = 41;  // odd: the passes take pixels in pairs
  l.processing_height_px = 24;
  l.fov_x_deg = 0.2;  // with a wide pupil: blur across the whole image
  l.fov_y_deg = 0.12;
  l.pupil_mm = 10;
  l.iterations = 2;
  l.weighted_iterations = 1;
  const LayerKernels w = make_layer_kernels(l, true), p = make_layer_kernels(l, false);
  size_t floats = 0;  // the premise: panel 0's plain SART kernels
  for (int k = 0; k < 2; ++k) floats += p.panel_kernel(k, 0).weights.size();
  ASSERT_GT(floats * sizeof(float), 65536u);
  const image::FocalStack target = textured_target(l);
  auto d = Decomposer::create(test::gpu_context(), l);
  ASSERT_TRUE(d) << d.error().message;
  auto gpu = d.value()->decompose(target);
  ASSERT_TRUE(gpu) << gpu.error().message;
  std::vector<image::Image> x(2, image::Image(41, 24, 3));
  for (const LayerKernels* k : {&w, &p}) {
    x = test::reference_precomputed_step(test::reference_weighted_target(target, *k), *k, x);
    for (auto& panel : x)
      for (float& v : panel.pixels) v = std::clamp(v, 0.0f, float(l.max_value));
  }
  for (int j = 0; j < 2; ++j)
    EXPECT_LT(max_difference(gpu.value().images[size_t(j)], x[size_t(j)]), 2e-5) << j;
  test::expect_no_validation_errors();
}

TEST(Decomposer, IterationCallbackSeesEveryIterateAndTheLastIsTheResult) {
  Layout l = test_layout(2, 0.6);
  l.iterations = 4;
  const image::FocalStack target = textured_target(l);
  auto d = Decomposer::create(test::gpu_context(), l);
  ASSERT_TRUE(d) << d.error().message;
  std::vector<PanelImages> seen;
  Decomposer::Options o;
  o.on_iteration = [&](int it, const PanelImages& p) {
    EXPECT_EQ(it, int(seen.size()) + 1);
    seen.push_back(p);
  };
  auto result = d.value()->decompose(target, o);
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(seen.size(), 4u);
  const auto cpu2 = test::reference_sart(target, make_layer_kernels(l, true), 2, 1.0f);
  EXPECT_LT(max_difference(seen[1].images[0], cpu2[0]), 2e-5);
  EXPECT_EQ(max_difference(seen[3].images[1], result.value().images[1]), 0.0);
  test::expect_no_validation_errors();
}

TEST(Decomposer, WeightedSartGetsCloserToTheTargetInFewIterations) {
  // On a target some panels can show exactly, four weighted iterations beat four plain ones and
  // both keep improving.
  for (auto [panels, volume] : {std::pair{2, 0.6}, {3, 0.6}, {3, 1.2}}) {
    Layout l = test_layout(panels, volume);
    const image::FocalStack target = textured_target(l);
    auto quality = [&](Solver s, int iterations) {
      l.solver = s;
      l.iterations = iterations;
      auto d = Decomposer::create(test::gpu_context(), l);
      EXPECT_TRUE(d) << d.error().message;
      auto p = d.value()->decompose(target);
      EXPECT_TRUE(p) << p.error().message;
      return perceived_psnr(p.value(), l, target);
    };
    const double weighted4 = quality(Solver::weighted_sart, 4);
    const double plain4 = quality(Solver::sart, 4);
    EXPECT_GT(weighted4, plain4) << layout_name(l);
    EXPECT_GT(quality(Solver::weighted_sart, 12), weighted4) << layout_name(l);
    EXPECT_GT(quality(Solver::sart, 12), plain4) << layout_name(l);
  }
  test::expect_no_validation_errors();
}

TEST(Decomposer, FourierSolvesAnExactlyShowableStack) {
  for (auto [panels, volume] : {std::pair{2, 0.6}, {3, 1.2}}) {
    Layout l = test_layout(panels, volume);
    l.solver = Solver::fourier;
    l.iterations = 0;
    const image::FocalStack target = textured_target(l);
    auto d = Decomposer::create(test::gpu_context(), l);
    ASSERT_TRUE(d) << d.error().message;
    auto p = d.value()->decompose(target);
    ASSERT_TRUE(p) << p.error().message;
    EXPECT_EQ(p.value().timings.iterations, 0);
    EXPECT_GT(p.value().timings.fourier_ms, 0.0);
    const double fourier = perceived_psnr(p.value(), l, target);
    EXPECT_GT(fourier, 40.0) << layout_name(l);
    // The decomposer's kept plan gives what a fresh solve gives.
    auto fresh = solve_fourier(l, target);
    ASSERT_TRUE(fresh) << fresh.error().message;
    EXPECT_LT(max_difference(fresh.value().images[0], p.value().images[0]), 1e-6);
    // Refinement by SART starts from the solution and must not lose much of it.
    l.iterations = 2;
    auto refined = Decomposer::create(test::gpu_context(), l).value()->decompose(target);
    ASSERT_TRUE(refined) << refined.error().message;
    EXPECT_GT(perceived_psnr(refined.value(), l, target), fourier - 1.0);
  }
  test::expect_no_validation_errors();
}

TEST(Decomposer, RejectsStacksThatDoNotFitTheLayout) {
  const Layout l = test_layout(2, 0.6);
  auto d = Decomposer::create(test::gpu_context(), l);
  ASSERT_TRUE(d) << d.error().message;
  image::FocalStack target = textured_target(l);
  image::FocalStack short_stack = target;
  short_stack.images.pop_back();
  short_stack.focus_D.pop_back();
  EXPECT_NE(d.value()->decompose(short_stack).error().message.find("needs 7 focal images"),
            std::string::npos);
  image::FocalStack moved = target;
  moved.focus_D[2] += 0.05;
  EXPECT_NE(d.value()->decompose(moved).error().message.find("focal image 2 is focused at"),
            std::string::npos);
  image::FocalStack nan = target;
  nan.images[4].pixels[17] = std::nanf("");
  EXPECT_NE(d.value()->decompose(nan).error().message.find("NaN"), std::string::npos);
  image::FocalStack small = target;
  small.images[0] = image::Image(64, 38, 3);
  EXPECT_NE(d.value()->decompose(small).error().message.find("is 64x38"), std::string::npos);
  Layout bad = l;
  bad.panels = 0;
  EXPECT_FALSE(Decomposer::create(test::gpu_context(), bad));
  // The passes read the stack as one image, its 7 focal images stacked vertically: one row
  // more than the device's tallest image allows.
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(test::gpu_context().physical_device(), &props);
  Layout tall = l;
  tall.processing_width_px = 4;
  tall.processing_height_px = int(props.limits.maxImageDimension2D / 7 + 1);
  auto too_tall = Decomposer::create(test::gpu_context(), tall);
  ASSERT_FALSE(too_tall);
  EXPECT_NE(too_tall.error().message.find(
                "7 images of " + std::to_string(tall.processing_height_px) +
                " rows stacked in one image exceed the device's " +
                std::to_string(props.limits.maxImageDimension2D) + " rows"),
            std::string::npos)
      << too_tall.error().message;
  test::expect_no_validation_errors();
}

TEST(DisplayStack, ResamplingInterpolatesInDioptersAndRefusesToExtrapolate) {
  image::FocalStack source;
  for (double f : {3.0, 2.0, 1.0}) {
    source.images.emplace_back(4, 2, 3, float(f));
    source.focus_D.push_back(f);
  }
  auto r = resample_stack(source, {2.5, 2.0, 1.25});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_FLOAT_EQ(r.value().images[0].pixels[0], 2.5f);
  EXPECT_FLOAT_EQ(r.value().images[1].pixels[5], 2.0f);
  EXPECT_FLOAT_EQ(r.value().images[2].pixels[3], 1.25f);
  EXPECT_NE(resample_stack(source, {3.5}).error().message.find("covers 1-3 D"), std::string::npos);
  source.images[1] = image::Image(3, 2, 3);
  EXPECT_NE(resample_stack(source, {2.0}).error().message.find("differ"), std::string::npos);
}

}  // namespace
}  // namespace mrfs::display
