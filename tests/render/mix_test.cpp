// Mixing of rendered and captured focal stacks and depth from focus: the GPU passes against
// their C++ references, the order of occlusion and blur, the real blur over virtual content,
// and bad input.
#include <algorithm>
#include <cmath>

#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>

#include "engine/render/depth_from_focus.h"
#include "engine/render/focal_stack.h"
#include "engine/render/mixer.h"
#include "tests/render/focal_stack_reference.h"
#include "tests/render/mix_reference.h"
#include "tests/support/test_support.h"

namespace mrfs::render {
namespace {
using scene::MixMode;

constexpr int W = 128, H = 76;

struct Gpu {
  std::unique_ptr<Renderer> raster;
  std::unique_ptr<FocalStackRenderer> focal;
  std::unique_ptr<Mixer> mixer;
  std::unique_ptr<DepthFromFocus> dff;
};
Gpu& gpu() {
  static Gpu g = [] {
    Gpu made;
    auto raster = Renderer::create(test::gpu_context());
    auto check = [](const auto& r) {
      if (!r) {
        ADD_FAILURE() << r.error().message;
        std::abort();
      }
    };
    check(raster);
    made.raster = std::move(raster.value());
    auto focal = FocalStackRenderer::create(test::gpu_context(), *made.raster);
    check(focal);
    made.focal = std::move(focal.value());
    auto mixer = Mixer::create(test::gpu_context());
    check(mixer);
    made.mixer = std::move(mixer.value());
    auto dff = DepthFromFocus::create(test::gpu_context());
    check(dff);
    made.dff = std::move(dff.value());
    return made;
  }();
  return g;
}

// f = 100 px, 2 px of CoC diameter per diopter; 8 planes 0.5 D apart over 0.5-4 D.
FocalStackSetup setup() {
  FocalStackSetup s;
  s.width_px = W;
  s.height_px = H;
  s.lens.height_px = H;
  s.lens.fov_y_deg = 2.0 * std::atan(0.38) * 180.0 / glm::pi<double>();
  s.lens.aperture_m = 0.02;
  s.settings.mpi_planes = 8;
  s.settings.mpi_far_D = 0.5f;
  s.settings.mpi_near_D = 4.0f;
  s.settings.dilation_iterations = 0;
  s.focus_D = {0.5, 2.5, 4.0};
  return s;
}

// A primary view of axis-aligned pixel rectangles at given diopters (nearest wins): the
// rendered content whose geometry the test knows exactly.
struct Rect {
  int x0, y0, x1, y1;
  float depth_D;
  glm::vec3 tint;
};
HostView view_of(const std::vector<Rect>& rects) {
  HostView v{image::Image(W, H, 4), image::Image(W, H, 1, std::numeric_limits<float>::infinity())};
  std::vector<float> nearest(size_t(W) * H, -1.0f);
  for (const Rect& r : rects)
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) {
        if (r.depth_D <= nearest[size_t(y) * W + x]) continue;
        nearest[size_t(y) * W + x] = r.depth_D;
        const float checker = ((x / 3 + y / 3) % 2) ? 1.0f : 0.5f;
        for (int c = 0; c < 3; ++c) v.color.at(x, y, c) = r.tint[c] * checker;
        v.color.at(x, y, 3) = 1.0f;
        v.depth.at(x, y, 0) = 1.0f / r.depth_D;
      }
  return v;
}

// The real world: a near bar (columns 56-71) at `bar_D` in front of a far background; as
// captured, a smooth gradient (its blur does not matter to these tests) and its depth map.
image::Image real_depth(float bar_D) {
  image::Image d(W, H, 1, 0.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 56; x < 72; ++x) d.at(x, y, 0) = bar_D;
  return d;
}
image::FocalStack captured(const std::vector<double>& focus) {
  image::FocalStack s;
  for (size_t i = 0; i < focus.size(); ++i) {
    image::Image img(W, H, 3);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        img.at(x, y, 0) = 0.1f + 0.5f * float(x) / W;
        img.at(x, y, 1) = 0.3f;
        img.at(x, y, 2) = 0.2f + 0.1f * float(i) + 0.4f * float(y) / H;
      }
    s.images.push_back(img);
    s.focus_D.push_back(focus[i]);
  }
  return s;
}

double max_difference(const image::Image& a, const image::Image& b) {
  EXPECT_TRUE(a.same_shape(b));
  double worst = 0;
  for (size_t i = 0; i < std::min(a.pixels.size(), b.pixels.size()); ++i)
    worst = std::max(worst, double(std::abs(a.pixels[i] - b.pixels[i])));
  return worst;
}

RenderedFocalStack render(const std::vector<Rect>& rects, const FocalStackSetup& s) {
  const std::vector<HostView> views = {view_of(rects)};
  auto r = gpu().focal->render_views(views, s);
  EXPECT_TRUE(r) << (r ? "" : r.error().message);
  return r ? std::move(r.value()) : RenderedFocalStack{};
}

MixInputs inputs(const RenderedFocalStack& r, const image::FocalStack& cap,
                 const image::Image& depth, const FocalStackSetup& s) {
  return {&r.stack, &r.depth_D, &cap, &depth, s.lens, occlusion_tolerance_D(s.settings)};
}

const std::vector<Rect> far_plane_and_near_square = {
    {0, 0, 100, H, 0.5f, {0.9f, 0.6f, 0.2f}},     // far virtual wall, behind the bar
    {40, 20, 64, 50, 4.0f, {0.2f, 0.4f, 1.0f}}};  // near virtual square, over the bar's edge

TEST(Mix, FilterWithRealDepthMatchesTheCpuReference) {
  FocalStackSetup s = setup();
  s.real_depth_D = real_depth(2.5f);
  const RenderedFocalStack gpu_stack = render(far_plane_and_near_square, s);
  ASSERT_EQ(gpu_stack.depth_D.size(), s.focus_D.size());
  const std::vector<HostView> views = {view_of(far_plane_and_near_square)};
  test::ReferenceMpi mpi = test::reference_mpi(views, s);
  std::vector<image::Image> depth;
  const image::FocalStack ref = test::reference_filter(mpi.planes, s, &depth);
  for (size_t i = 0; i < s.focus_D.size(); ++i) {
    // The MPI is stored in half floats, rounded by the device toward zero or to nearest: up to
    // one half-float step (1/1024 below 1) from the reference's MPI.
    EXPECT_LE(max_difference(gpu_stack.stack.images[i], ref.images[i]), 1.0 / 1024.0) << i;
    EXPECT_LT(max_difference(gpu_stack.depth_D[i], depth[i]), 1e-4) << i;
  }
  test::expect_no_validation_errors();
}

TEST(Mix, EveryModeMatchesTheCpuReference) {
  FocalStackSetup s = setup();
  const image::Image depth = real_depth(2.5f);
  s.real_depth_D = depth;
  const RenderedFocalStack r = render(far_plane_and_near_square, s);
  const image::FocalStack cap = captured(s.focus_D);
  const MixInputs in = inputs(r, cap, depth, s);
  for (MixMode mode : {MixMode::over, MixMode::phantom, MixMode::paper}) {
    auto mixed = gpu().mixer->mix(in, mode);
    ASSERT_TRUE(mixed) << mixed.error().message;
    const image::FocalStack ref = test::reference_mix(in, mode);
    for (size_t i = 0; i < s.focus_D.size(); ++i)
      EXPECT_LT(max_difference(mixed.value().stack.images[i], ref.images[i]), 1e-4)
          << mix_mode_name(mode) << " image " << i;
    EXPECT_GE(mixed.value().gpu_ms, 0.0);
  }
  test::expect_no_validation_errors();
}

// The real bar (2.5 D) hides the far virtual wall; the near virtual square (4 D) is in front
// of the bar. Focused far (0.5 D), the square's blurred rim spreads over the bar and must stay
// there, while none of the wall's blur may land on the bar. Deciding occlusion after the blur
// (the filter not told the real depth) loses the rim: the composite of rim and wall averages
// to a depth behind the bar.
TEST(Mix, OcclusionIsDecidedBeforeTheVirtualBlur) {
  FocalStackSetup s = setup();
  const image::Image depth = real_depth(2.5f);
  const image::FocalStack cap = captured(s.focus_D);
  s.real_depth_D = depth;
  const RenderedFocalStack right = render(far_plane_and_near_square, s);
  s.real_depth_D = {};
  const RenderedFocalStack wrong = render(far_plane_and_near_square, s);
  auto right_mix = gpu().mixer->mix(inputs(right, cap, depth, s), MixMode::phantom);
  auto wrong_mix = gpu().mixer->mix(inputs(wrong, cap, depth, s), MixMode::phantom);
  ASSERT_TRUE(right_mix && wrong_mix);
  const image::Image& good = right_mix.value().stack.images[0];  // focused at 0.5 D
  const image::Image& bad = wrong_mix.value().stack.images[0];
  // On the bar far from the square (rows 0-9, beyond its 3.5 px blur): exactly the video.
  for (int y = 0; y < 10; ++y)
    for (int x = 56; x < 72; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(good.at(x, y, c), cap.images[0].at(x, y, c), 1e-5);
  // Just right of the square's edge (column 64), on the bar: its blurred rim is kept.
  double rim_right = 0, rim_wrong = 0;
  for (int y = 25; y < 45; ++y)
    for (int x = 64; x < 67; ++x) {
      rim_right += std::abs(good.at(x, y, 2) - cap.images[0].at(x, y, 2));
      rim_wrong += std::abs(bad.at(x, y, 2) - cap.images[0].at(x, y, 2));
    }
  EXPECT_GT(rim_right, 1.0) << "the near square's blur over the bar is missing";
  EXPECT_LT(rim_wrong, 0.5 * rim_right) << "deciding after the blur should lose the rim";
  test::expect_no_validation_errors();
}

// A real bar at 4 D, out of focus at 0.5 D (3.5 px PSF radius), in front of the far virtual
// wall: `paper` lets the bar's blur cover the wall beside it, `phantom` does not; a virtual
// square at 4 D in front of a real bar at 2.5 D is never covered by the bar's blur.
TEST(Mix, RealBlurSpreadsOnlyOverVirtualContentBehindIt) {
  FocalStackSetup s = setup();
  const image::FocalStack cap = captured(s.focus_D);
  const image::Image near_bar = real_depth(4.0f);
  s.real_depth_D = near_bar;
  const std::vector<Rect> wall = {{0, 0, W, H, 0.5f, {0.9f, 0.6f, 0.2f}}};
  const RenderedFocalStack r = render(wall, s);
  auto paper = gpu().mixer->mix(inputs(r, cap, near_bar, s), MixMode::paper);
  auto phantom = gpu().mixer->mix(inputs(r, cap, near_bar, s), MixMode::phantom);
  ASSERT_TRUE(paper && phantom);
  const image::Image& a = paper.value().stack.images[0];
  const image::Image& b = phantom.value().stack.images[0];
  const image::Image& video = cap.images[0];
  auto video_share = [&](const image::Image& img, int x, int y) {  // 0: all wall, 1: all video
    return (img.at(x, y, 0) - r.stack.images[0].at(x, y, 0)) /
           (video.at(x, y, 0) - r.stack.images[0].at(x, y, 0));
  };
  EXPECT_NEAR(video_share(b, 54, 30), 0.0, 1e-4);  // phantom: no real blur beside the bar
  EXPECT_GT(video_share(a, 55, 30), 0.2);          // paper: the bar's blur covers the wall
  EXPECT_GT(video_share(a, 55, 30), video_share(a, 53, 30));  // fading with distance
  EXPECT_NEAR(video_share(a, 45, 30), 0.0, 1e-4);  // beyond the PSF's reach
  EXPECT_NEAR(video_share(a, 60, 30), 1.0, 1e-4);  // on the bar: the video

  // A virtual square in front of a real bar at 2.5 D: untouched by the bar's blur.
  const image::Image mid_bar = real_depth(2.5f);
  s.real_depth_D = mid_bar;
  const std::vector<Rect> square = {{30, 10, 90, 60, 4.0f, {0.2f, 0.4f, 1.0f}}};
  const RenderedFocalStack front = render(square, s);
  auto over = gpu().mixer->mix(inputs(front, cap, mid_bar, s), MixMode::over);
  auto mixed = gpu().mixer->mix(inputs(front, cap, mid_bar, s), MixMode::paper);
  ASSERT_TRUE(over && mixed);
  EXPECT_LT(max_difference(over.value().stack.images[0], mixed.value().stack.images[0]), 1e-5);
  test::expect_no_validation_errors();
}

TEST(Mix, BadInputGetsAClearError) {
  FocalStackSetup s = setup();
  const image::Image depth = real_depth(2.5f);
  const RenderedFocalStack r = render(far_plane_and_near_square, s);
  image::FocalStack cap = captured(s.focus_D);
  auto message = [&](const MixInputs& in, MixMode mode) {
    auto m = gpu().mixer->mix(in, mode);
    return m ? std::string() : m.error().message;
  };
  image::FocalStack shifted = cap;
  shifted.focus_D[1] += 0.3;
  EXPECT_NE(message(inputs(r, shifted, depth, s), MixMode::paper).find("captured at"),
            std::string::npos);
  image::FocalStack fewer = cap;
  fewer.images.pop_back();
  fewer.focus_D.pop_back();
  EXPECT_NE(message(inputs(r, fewer, depth, s), MixMode::over).find("3 images"), std::string::npos);
  image::Image nan_depth = depth;
  nan_depth.at(3, 4, 0) = std::nanf("");
  EXPECT_NE(message(inputs(r, cap, nan_depth, s), MixMode::paper).find("pixel (3, 4)"),
            std::string::npos);
  image::Image negative = depth;
  negative.at(5, 6, 0) = -1.0f;
  EXPECT_NE(message(inputs(r, cap, negative, s), MixMode::phantom).find(">= 0 D"),
            std::string::npos);
  const image::Image small(W / 2, H, 1);
  EXPECT_NE(message(inputs(r, cap, small, s), MixMode::paper).find("not one channel"),
            std::string::npos);
  MixInputs no_depth = inputs(r, cap, depth, s);
  no_depth.real_depth_D = nullptr;
  EXPECT_NE(message(no_depth, MixMode::paper).find("needs a real depth map"), std::string::npos);
  // The filter refuses a bad real depth map too, and DDC with one.
  FocalStackSetup bad = s;
  bad.real_depth_D = nan_depth;
  EXPECT_FALSE(validate(bad));
  bad.real_depth_D = depth;
  bad.settings.method = scene::FocalStackMethod::ddc;
  EXPECT_FALSE(validate(bad));
  test::expect_no_validation_errors();
}

// A captured stack of a textured scene: a far wall (0.7 D) and a near card (3.2 D) with a
// textureless patch, rendered through the focal-stack filter at seven focus distances.
image::FocalStack textured_capture(const FocalStackSetup& camera) {
  FocalStackSetup s = camera;
  s.settings.mpi_planes = 32;
  s.settings.mpi_far_D = 0.5f;
  s.settings.mpi_near_D = 4.0f;
  s.focus_D = {0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5};
  HostView v{image::Image(W, H, 4), image::Image(W, H, 1)};
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const bool card = x >= 70 && x < 110 && y >= 15 && y < 60;
      const bool flat = card && x >= 80 && x < 100 && y >= 27 && y < 48;
      const unsigned hash = unsigned(x) * 73856093u ^ unsigned(y) * 19349663u;
      const float noise = float((hash >> 7) % 1000) / 1000.0f;
      const float value = flat ? 0.5f : 0.15f + 0.8f * noise;
      v.color.at(x, y, 0) = value;
      v.color.at(x, y, 1) = card ? value : 0.7f * value;
      v.color.at(x, y, 2) = card ? 0.5f * value : value;
      v.color.at(x, y, 3) = 1.0f;
      v.depth.at(x, y, 0) = card ? 1.0f / 3.2f : 1.0f / 0.7f;
    }
  const std::vector<HostView> views = {v};
  auto r = gpu().focal->render_views(views, s);
  EXPECT_TRUE(r);
  image::FocalStack stack;
  for (size_t i = 0; i < s.focus_D.size(); ++i) {
    stack.images.push_back(image::to_rgb(r.value().stack.images[i]));
    stack.focus_D.push_back(s.focus_D[i]);
  }
  return stack;
}

TEST(DepthFromFocus, MatchesTheCpuReference) {
  const image::FocalStack stack = textured_capture(setup());
  DepthFromFocusOptions o;
  auto gpu_result = gpu().dff->estimate(stack, o);
  ASSERT_TRUE(gpu_result) << gpu_result.error().message;
  const test::ReferenceDepthFromFocus ref = test::reference_depth_from_focus(stack, o);
  EXPECT_LT(max_difference(gpu_result.value().confidence, ref.confidence), 1e-3);
  EXPECT_LT(max_difference(gpu_result.value().all_in_focus, ref.all_in_focus), 1e-6);
  // The fill divides small sums: compare with a tolerance that float rounding allows.
  EXPECT_LT(max_difference(gpu_result.value().depth_D, ref.depth_D), 2e-3);
  EXPECT_GT(gpu_result.value().gpu_ms, 0.0);
  test::expect_no_validation_errors();
}

TEST(DepthFromFocus, RecoversTheDepthOfTexturedSurfacesAndFillsTheFlatPatch) {
  const image::FocalStack stack = textured_capture(setup());
  auto r = gpu().dff->estimate(stack);
  ASSERT_TRUE(r) << r.error().message;
  const image::Image& d = r.value().depth_D;
  std::vector<double> wall_error, card_error;
  for (int y = 5; y < H - 5; ++y)
    for (int x = 5; x < W - 5; ++x) {
      const bool card = x >= 74 && x < 106 && y >= 19 && y < 56;
      const bool wall = x < 62 || y < 8;
      if (card) card_error.push_back(std::abs(d.at(x, y, 0) - 3.2));
      if (wall) wall_error.push_back(std::abs(d.at(x, y, 0) - 0.7));
    }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  EXPECT_LT(median(wall_error), 0.25);
  EXPECT_LT(median(card_error), 0.25);
  // The textureless patch has no confident estimate of its own but is filled from the card.
  EXPECT_LT(r.value().confidence.at(90, 37, 0), 0.2f);
  EXPECT_NEAR(d.at(90, 37, 0), 3.2, 0.4);
  EXPECT_GT(r.value().confident_fraction(), 0.5);
  test::expect_no_validation_errors();
}

TEST(DepthFromFocus, BadInputGetsAClearError) {
  image::FocalStack one = captured({1.0});
  auto a = gpu().dff->estimate(one);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("at least two"), std::string::npos);
  image::FocalStack same = captured({1.0, 1.0});
  auto b = gpu().dff->estimate(same);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("same focus distance"), std::string::npos);
  image::FocalStack sizes = captured({1.0, 2.0});
  sizes.images[1] = image::Image(W / 2, H, 3);
  auto c = gpu().dff->estimate(sizes);
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("focal image 1"), std::string::npos);
}

}  // namespace
}  // namespace mrfs::render
