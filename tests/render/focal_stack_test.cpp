#include <cmath>

#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>

#include "engine/image/metrics.h"
#include "engine/render/focal_stack.h"
#include "tests/render/focal_stack_reference.h"
#include "tests/support/test_support.h"

namespace mrfs::render {
namespace {
using scene::Scene;

constexpr int test_width = 128, test_height = 76;

struct Renderers {
  std::unique_ptr<Renderer> raster;
  std::unique_ptr<FocalStackRenderer> focal;
};

Renderers& renderers() {
  static Renderers r = [] {
    Renderers made;
    auto raster = Renderer::create(test::gpu_context());
    if (!raster) {
      ADD_FAILURE() << raster.error().message;
      std::abort();
    }
    made.raster = std::move(raster.value());
    auto focal = FocalStackRenderer::create(test::gpu_context(), *made.raster);
    if (!focal) {
      ADD_FAILURE() << focal.error().message;
      std::abort();
    }
    made.focal = std::move(focal.value());
    return made;
  }();
  return r;
}
FocalStackRenderer& focal_renderer() { return *renderers().focal; }

// A small stack: 8 planes at 0.5, 1.0, ..., 4.0 D; a lens with f = 100 px exactly and a wide
// aperture so that blur kernels span several pixels at 128x76.
// The MPI atlases hold half floats; the reference rounds to them too, but a device may round
// toward zero where it rounds to nearest: one half-float step of a value below 1 apart.
constexpr double half_step = 1.0 / 1024.0;
// The focal images are half floats too, rounded (toward zero on lavapipe: up to 1/2048 below 1)
// at every plane composited into a pixel, two layers here, on top of the float rounding of the
// disk sums.
constexpr double focal_tolerance = half_step + 1e-4;

FocalStackSetup small_setup() {
  FocalStackSetup s;
  s.width_px = test_width;
  s.height_px = test_height;
  s.lens.height_px = test_height;
  s.lens.fov_y_deg = 2.0 * std::atan(0.38) * 180.0 / glm::pi<double>();
  s.lens.aperture_m = 0.02;  // 2 px of CoC diameter per diopter
  s.settings.mpi_planes = 8;
  s.settings.mpi_far_D = 0.5f;
  s.settings.mpi_near_D = 4.0f;
  s.focus_D = {1.0, 2.5, 4.0};
  return s;
}

// Fronto-parallel textured rectangles, ray cast from a view displaced by offset_m: a stand-in
// for rendered views whose geometry is known exactly. Depths sit on MPI planes.
struct Layer {
  float depth_m;
  glm::vec2 lo, hi;   // extent in metres at that depth (x right, y up)
  glm::vec2 hole_lo{0}, hole_hi{0};  // a rectangular hole (empty when lo == hi)
  glm::vec3 tint;
};

HostView cast_view(const std::vector<Layer>& layers, glm::vec2 offset_m, const FocalStackSetup& s) {
  HostView v{image::Image(s.width_px, s.height_px, 4), image::Image(s.width_px, s.height_px, 1),
             offset_m};
  const double f = s.lens.focal_length_px();
  for (int y = 0; y < s.height_px; ++y)
    for (int x = 0; x < s.width_px; ++x) {
      float nearest = std::numeric_limits<float>::infinity();
      for (const Layer& l : layers) {
        const float wx = float((x + 0.5 - s.width_px / 2.0) / f) * l.depth_m + offset_m.x;
        const float wy = float(-(y + 0.5 - s.height_px / 2.0) / f) * l.depth_m + offset_m.y;
        const bool in = wx >= l.lo.x && wx < l.hi.x && wy >= l.lo.y && wy < l.hi.y;
        const bool in_hole =
            wx >= l.hole_lo.x && wx < l.hole_hi.x && wy >= l.hole_lo.y && wy < l.hole_hi.y;
        if (!in || in_hole || l.depth_m >= nearest) continue;
        nearest = l.depth_m;
        const float checker = (int(std::floor(wx * 40)) + int(std::floor(wy * 40))) % 2 ? 1.0f : 0.4f;
        for (int c = 0; c < 3; ++c) v.color.at(x, y, c) = l.tint[c] * checker;
        v.color.at(x, y, 3) = 1.0f;
      }
      v.depth.at(x, y, 0) = nearest;
    }
  return v;
}

// A background at 0.5 D and a holed foreground at 3.5 D, with the foreground well inside the
// frame so that many tiles are empty on its plane.
std::vector<Layer> two_layer_scene() {
  return {{2.0f, {-2, -2}, {2, 2}, {0, 0}, {0, 0}, {0.9f, 0.7f, 0.3f}},
          {1.0f / 3.5f, {-0.05f, -0.04f}, {0.06f, 0.05f}, {0.0f, -0.01f}, {0.02f, 0.02f},
           {0.2f, 0.5f, 1.0f}}};
}

std::vector<HostView> five_views(const FocalStackSetup& s) {
  const auto layers = two_layer_scene();
  const float a = float(s.lens.aperture_m / 2 / std::sqrt(2.0));
  std::vector<HostView> views;
  for (glm::vec2 o : {glm::vec2(0), {-a, a}, {a, a}, {-a, -a}, {a, -a}})
    views.push_back(cast_view(layers, o, s));
  return views;
}

double max_difference(const image::Image& a, const image::Image& b) {
  EXPECT_EQ(a.pixels.size(), b.pixels.size());
  double worst = 0;
  for (size_t i = 0; i < std::min(a.pixels.size(), b.pixels.size()); ++i)
    worst = std::max(worst, double(std::abs(a.pixels[i] - b.pixels[i])));
  return worst;
}

size_t nonempty(const image::Image& rgba) {
  size_t n = 0;
  for (size_t i = 3; i < rgba.pixels.size(); i += 4) n += rgba.pixels[i] > 0;
  return n;
}

TEST(FocalStack, MpiGenerationMatchesTheCpuReference) {
  FocalStackSetup setup = small_setup();
  setup.settings.dilation_iterations = 0;
  setup.keep_mpi = true;
  const auto views = five_views(setup);
  auto gpu = focal_renderer().render_views(views, setup);
  ASSERT_TRUE(gpu) << gpu.error().message;
  const test::ReferenceMpi cpu = test::reference_mpi(views, setup);
  ASSERT_EQ(gpu.value().mpi.size(), cpu.planes.size());
  size_t filled_by_secondaries = 0;
  for (size_t k = 0; k < cpu.planes.size(); ++k) {
    EXPECT_LE(max_difference(gpu.value().mpi[k], cpu.planes[k]), half_step) << "plane " << k;
    filled_by_secondaries += nonempty(cpu.planes[k]);
  }
  // The primary view fills each pixel once; the secondaries add hidden background.
  EXPECT_GT(filled_by_secondaries, size_t(test_width * test_height) + 50);
  test::expect_no_validation_errors();
}

TEST(FocalStack, ConsecutiveStacksStartFromAnEmptyMpi) {
  // The second stack reuses the atlases, emptied only where the first wrote: nothing of the
  // first may remain.
  FocalStackSetup setup = small_setup();
  setup.keep_mpi = true;
  ASSERT_TRUE(focal_renderer().render_views(five_views(setup), setup));
  const std::vector<Layer> front_only = {two_layer_scene()[1]};
  const std::vector<HostView> views = {cast_view(front_only, glm::vec2(0), setup)};
  auto second = focal_renderer().render_views(views, setup);
  ASSERT_TRUE(second) << second.error().message;
  test::ReferenceMpi cpu = test::reference_mpi(views, setup);
  test::reference_dilate(cpu, setup);
  for (size_t k = 0; k < cpu.planes.size(); ++k)
    EXPECT_LE(max_difference(second.value().mpi[k], cpu.planes[k]), half_step) << "plane " << k;
  EXPECT_EQ(nonempty(second.value().mpi[0]), size_t(0)) << "the first stack's background is gone";
  test::expect_no_validation_errors();
}

TEST(FocalStack, EdgeDilationMatchesTheCpuReference) {
  FocalStackSetup setup = small_setup();
  setup.keep_mpi = true;
  const std::vector<HostView> views = {five_views(setup)[0]};  // primary only: holes to dilate
  auto gpu = focal_renderer().render_views(views, setup);
  ASSERT_TRUE(gpu) << gpu.error().message;
  test::ReferenceMpi cpu = test::reference_mpi(views, setup);
  const size_t before = nonempty(cpu.planes[0]);
  test::reference_dilate(cpu, setup);
  EXPECT_GT(nonempty(cpu.planes[0]), before) << "dilation grows the background under the front";
  for (size_t k = 0; k < cpu.planes.size(); ++k)
    EXPECT_LE(max_difference(gpu.value().mpi[k], cpu.planes[k]), half_step) << "plane " << k;
  test::expect_no_validation_errors();
}

// Dilation carried across a tile border from one iteration to the next: a far surface ends two
// pixels before the border at x = 32 and a near one hides the far plane beyond, so the first
// iteration fills x = 30, 31 and only the second reaches the next tile. Later iterations run
// only next to the tiles the one before changed: that tile, unchanged by the first, is one.
TEST(FocalStack, EdgeDilationCrossesTilesFromIterationToIteration) {
  FocalStackSetup setup = small_setup();
  setup.keep_mpi = true;
  ASSERT_EQ(setup.settings.dilation_iterations, 3);
  ASSERT_EQ(setup.settings.dilation_size, 5);
  HostView view{image::Image(setup.width_px, setup.height_px, 4),
                image::Image(setup.width_px, setup.height_px, 1), glm::vec2(0)};
  for (int y = 0; y < setup.height_px; ++y)
    for (int x = 0; x < setup.width_px; ++x) {
      const float colour[4] = {0.2f + 0.005f * float(x), 0.4f, 0.6f - 0.004f * float(y), 1.0f};
      for (int c = 0; c < 4; ++c) view.color.at(x, y, c) = colour[c];
      view.depth.at(x, y, 0) = x < 30 ? 1.0f : 1.0f / 3.5f;  // planes 1 (1 D) and 6 (3.5 D)
    }
  const std::vector<HostView> views = {view};
  auto gpu = focal_renderer().render_views(views, setup);
  ASSERT_TRUE(gpu) << gpu.error().message;
  test::ReferenceMpi cpu = test::reference_mpi(views, setup);
  test::reference_dilate(cpu, setup);
  EXPECT_GT(cpu.planes[1].at(35, 10, 3), 0.0f) << "three iterations of 2 px reach x = 35";
  EXPECT_EQ(cpu.planes[1].at(36, 10, 3), 0.0f);
  for (size_t k = 0; k < cpu.planes.size(); ++k)
    EXPECT_LE(max_difference(gpu.value().mpi[k], cpu.planes[k]), half_step) << "plane " << k;
  test::expect_no_validation_errors();
}

// The passes that write the MPI (primary, warps, dilation) mark the tiles they fill, and the
// tile lists and row prefix sums trust those marks: every tile with colour must be marked, and
// only those.
TEST(FocalStack, OccupancyMarksExactlyTheTilesWithColour) {
  FocalStackSetup setup = small_setup();
  setup.keep_mpi = true;
  ASSERT_GT(setup.settings.dilation_iterations, 0);
  const std::vector<HostView> all = five_views(setup);
  // And one where a plane's colour comes only from a secondary view: the primary sees a near
  // wall everywhere, a secondary a far patch that the wall hides from the primary.
  HostView wall{image::Image(setup.width_px, setup.height_px, 4),
                image::Image(setup.width_px, setup.height_px, 1), glm::vec2(0)};
  HostView patch = wall;
  patch.offset_m = all[1].offset_m;
  for (int y = 0; y < setup.height_px; ++y)
    for (int x = 0; x < setup.width_px; ++x) {
      wall.color.at(x, y, 3) = 1.0f;
      wall.depth.at(x, y, 0) = 1.0f / 3.5f;
      const bool in_patch = x >= 40 && x < 60 && y >= 20 && y < 40;
      patch.color.at(x, y, 1) = patch.color.at(x, y, 3) = in_patch ? 1.0f : 0.0f;
      patch.depth.at(x, y, 0) = in_patch ? 2.0f : std::numeric_limits<float>::infinity();
    }
  const std::vector<HostView> primary_only = {all[0]}, wall_and_patch = {wall, patch};
  for (const auto& views : {all, primary_only, wall_and_patch}) {
    auto gpu = focal_renderer().render_views(views, setup);
    ASSERT_TRUE(gpu) << gpu.error().message;
    const auto& planes = gpu.value().mpi;
    const int tiles_x = (setup.width_px + 15) / 16, tiles_y = (setup.height_px + 15) / 16;
    ASSERT_EQ(gpu.value().occupancy.size(), planes.size() * size_t(tiles_x * tiles_y));
    size_t marked = 0;
    for (size_t k = 0; k < planes.size(); ++k)
      for (int ty = 0; ty < tiles_y; ++ty)
        for (int tx = 0; tx < tiles_x; ++tx) {
          bool colour = false;
          for (int y = ty * 16; y < std::min(ty * 16 + 16, setup.height_px); ++y)
            for (int x = tx * 16; x < std::min(tx * 16 + 16, setup.width_px); ++x)
              colour = colour || planes[k].at(x, y, 3) > 0.0f;
          const uint32_t mark = gpu.value().occupancy[(k * tiles_y + ty) * tiles_x + tx];
          EXPECT_EQ(mark, colour ? 1u : 0u) << "plane " << k << " tile " << tx << ", " << ty;
          marked += mark;
        }
    EXPECT_GT(marked, 0u);
    if (views.size() == 2) {  // the patch, warped in from the secondary view, and its dilation
      EXPECT_GE(nonempty(planes[0]), size_t(20 * 20)) << "the far patch is in the far plane";
    }
  }
  test::expect_no_validation_errors();
}

TEST(FocalStack, SortedAndNaiveFilteringMatchTheCpuReference) {
  FocalStackSetup setup = small_setup();
  setup.keep_mpi = true;
  setup.settings.filter = scene::CocFilter::sorted;
  const auto views = five_views(setup);
  auto sorted = focal_renderer().render_views(views, setup);
  ASSERT_TRUE(sorted) << sorted.error().message;
  setup.settings.filter = scene::CocFilter::naive;
  auto naive = focal_renderer().render_views(views, setup);
  ASSERT_TRUE(naive) << naive.error().message;
  const image::FocalStack cpu = test::reference_filter(sorted.value().mpi, setup);
  ASSERT_EQ(sorted.value().stack.size(), setup.focus_D.size());
  for (size_t i = 0; i < cpu.size(); ++i) {
    EXPECT_LT(max_difference(sorted.value().stack.images[i], cpu.images[i]), focal_tolerance) << i;
    EXPECT_LT(max_difference(naive.value().stack.images[i], cpu.images[i]), focal_tolerance) << i;
    EXPECT_EQ(sorted.value().stack.focus_D[i], setup.focus_D[i]);
  }
  EXPECT_GT(sorted.value().gpu.filter_ms, 0.0);
  test::expect_no_validation_errors();
}

// The spans filter sums each disk row by row from prefix sums: the same weights as the
// reference's tap loop, in another order.
TEST(FocalStack, SpansFilteringMatchesTheCpuReference) {
  FocalStackSetup setup = small_setup();
  setup.keep_mpi = true;
  setup.settings.filter = scene::CocFilter::spans;
  struct Case {
    std::vector<double> focus_D;
    double aperture_m;
    int width_px;
  };
  // The second run with wide disks (up to 9 px radius): many rows, rows that begin and end
  // inside the content's range. The third at an odd width, where the last invocation of each
  // row (two pixels) has one pixel in the image, and four focal images, which the atlas holds
  // two by two: a pixel past a focal image's right edge is in the next one.
  const Case cases[] = {{{0.7, 1.5, 2.5, 3.6}, 0.02, test_width},
                        {{0.5, 2.0, 4.0}, 0.05, test_width},
                        {{0.5, 1.5, 2.5, 4.0}, 0.05, test_width - 1}};
  for (const Case& c : cases) {
    setup.focus_D = c.focus_D;
    setup.lens.aperture_m = c.aperture_m;
    setup.width_px = c.width_px;
    auto spans = focal_renderer().render_views(five_views(setup), setup);
    ASSERT_TRUE(spans) << spans.error().message;
    const image::FocalStack cpu = test::reference_filter(spans.value().mpi, setup);
    ASSERT_EQ(spans.value().stack.size(), c.focus_D.size());
    for (size_t i = 0; i < cpu.size(); ++i) {
      EXPECT_LT(max_difference(spans.value().stack.images[i], cpu.images[i]), focal_tolerance) << i;
      EXPECT_GT(nonempty(spans.value().stack.images[i]), size_t(100)) << i;
    }
  }
  test::expect_no_validation_errors();
}

// Without the depth (FocalStackSetup::keep_depth false), the filters write the same colours
// and no depth; with it, every focal image has its depth.
TEST(FocalStack, TheFiltersKeepTheDepthOnlyWhereAsked) {
  FocalStackSetup setup = small_setup();
  const auto views = five_views(setup);
  for (auto filter : {scene::CocFilter::spans, scene::CocFilter::sorted}) {
    setup.settings.filter = filter;
    setup.keep_depth = true;
    auto with = focal_renderer().render_views(views, setup);
    ASSERT_TRUE(with) << with.error().message;
    setup.keep_depth = false;
    auto without = focal_renderer().render_views(views, setup);
    ASSERT_TRUE(without) << without.error().message;
    ASSERT_EQ(with.value().depth_D.size(), setup.focus_D.size());
    EXPECT_TRUE(without.value().depth_D.empty());
    for (size_t i = 0; i < setup.focus_D.size(); ++i) {
      EXPECT_EQ(max_difference(with.value().stack.images[i], without.value().stack.images[i]), 0.0)
          << i;
      double depth_sum = 0;
      for (float d : with.value().depth_D[i].pixels) depth_sum += d;
      EXPECT_GT(depth_sum, 0.0) << i;
    }
  }
  test::expect_no_validation_errors();
}

TEST(FocalStack, SortedFilteringOfElevenFocalImagesMatchesTheCpuReference) {
  FocalStackSetup setup = small_setup();
  setup.keep_mpi = true;
  setup.focus_D.clear();
  for (int i = 0; i < 11; ++i) setup.focus_D.push_back(0.5 + 0.35 * i);
  setup.settings.filter = scene::CocFilter::sorted;
  auto sorted = focal_renderer().render_views(five_views(setup), setup);
  ASSERT_TRUE(sorted) << sorted.error().message;
  const image::FocalStack cpu = test::reference_filter(sorted.value().mpi, setup);
  ASSERT_EQ(sorted.value().stack.size(), size_t(11));
  for (size_t i = 0; i < cpu.size(); ++i)
    EXPECT_LT(max_difference(sorted.value().stack.images[i], cpu.images[i]), focal_tolerance) << i;
  test::expect_no_validation_errors();
}

TEST(FocalStack, DdcMatchesTheCpuReference) {
  FocalStackSetup setup = small_setup();
  const HostView view = five_views(setup)[0];
  auto gpu = focal_renderer().render_ddc(view, setup);
  ASSERT_TRUE(gpu) << gpu.error().message;
  const image::FocalStack cpu = test::reference_ddc(view, setup);
  for (size_t i = 0; i < cpu.size(); ++i)
    EXPECT_LT(max_difference(gpu.value().stack.images[i], cpu.images[i]), focal_tolerance) << i;
  test::expect_no_validation_errors();
}

TEST(FocalStack, DiskTapsAreOrderedByDistanceInWholeRings) {
  const auto taps = disk_taps(3.2);
  ASSERT_FALSE(taps.empty());
  EXPECT_EQ(taps[0], glm::vec4(0, 0, 0, 1));  // the centre is a ring of its own
  EXPECT_EQ(taps[1].w, 5.0f);                 // then the four at distance 1
  for (size_t i = 1; i < taps.size(); ++i) {
    EXPECT_LE(taps[i - 1].z, taps[i].z);
    // Every ring ends where the distance changes.
    EXPECT_EQ(taps[i - 1].w == float(i), taps[i - 1].z != taps[i].z) << i;
  }
  EXPECT_EQ(taps.back().w, float(taps.size()));
  EXPECT_GT(float(taps.size()), disk_area_px(3.2f) + 8.0f) << "a margin of whole rings";
  EXPECT_FLOAT_EQ(disk_area_px(0.1f), 1.0f);
  EXPECT_FLOAT_EQ(disk_area_px(2.0f), 3.14159265f * 4.0f);
}

TEST(FocalStack, ApertureGridKeepsPointsInsideTheAperture) {
  const auto grid = aperture_grid(0.004, 31);
  EXPECT_GT(grid.size(), size_t(700));  // pi / 4 of 961
  EXPECT_LT(grid.size(), size_t(780));
  for (glm::vec2 p : grid) EXPECT_LE(glm::length(p), 0.002f + 1e-7f);
  EXPECT_EQ(aperture_grid(0.004, 1).size(), size_t(1));
}

// A scene for the whole path through the rasterizer.
Scene plane_scene(float depth_m, float aperture_mm, scene::FocalStackMethod method) {
  Scene s;
  const core::Entity cam = s.registry.create();
  s.registry.emplace<scene::Transform>(cam);
  auto& rig = s.registry.emplace<scene::RigCamera>(cam);
  rig.aperture_mm = aperture_mm;
  rig.width_px = test_width;
  rig.height_px = test_height;
  const core::Entity plane = s.registry.create();
  s.registry.emplace<scene::Transform>(plane, core::null_entity, glm::vec3(0, 0, -depth_m),
                                       glm::quat(1, 0, 0, 0), glm::vec3(0.2f, 0.2f, 1));
  s.registry.emplace<scene::Mesh>(plane, "builtin:plane", 0);
  s.registry.emplace<scene::Material>(plane, glm::vec4(0.9f, 0.6f, 0.2f, 1));
  s.registry.emplace<scene::VirtualContent>(plane);
  const core::Entity settings = s.registry.create();
  auto& fs = s.registry.emplace<scene::FocalStackSettings>(settings);
  fs.method = method;
  fs.accum_grid = 9;
  return s;
}

image::Image blur_reference(const image::Image& sharp, double radius) {
  FocalStackSetup setup = small_setup();
  setup.focus_D = {1.0};
  std::vector<image::Image> planes = {image::Image(sharp.width, sharp.height, 4), sharp};
  setup.settings.mpi_planes = 2;
  // Plane 1 (4 D) blurred with `radius`: choose the aperture that gives it at 3 D of defocus.
  setup.lens.fov_y_deg = 30.0;
  setup.lens.aperture_m = radius * 2.0 / (setup.lens.focal_length_px() * 3.0);
  return test::reference_filter(planes, setup).images[0];
}

TEST(FocalStack, AccumulationFocusesTheFocusPlaneAndBlursTheRestLikeADisk) {
  Scene s = plane_scene(0.5f, 40.0f, scene::FocalStackMethod::accum);
  scene::AssetCache assets;
  const double focus[] = {2.0, 0.5};
  auto gt = focal_renderer().render(s, assets, scene::Eye::left, focus);
  ASSERT_TRUE(gt) << gt.error().message;
  auto view = camera_view(s, find_camera(s, scene::Eye::left));
  ASSERT_TRUE(view);
  auto sharp = renderers().raster->render(s, assets, view.value(), nullptr);
  ASSERT_TRUE(sharp);
  // In focus (2 D = 0.5 m): the accumulated image is the sharp render.
  EXPECT_GT(image::psnr(gt.value().stack.images[0], sharp.value().color, 1.0), 40.0);
  // Focused at 0.5 D: a disk of 40 mm x f x 1.5 D; the accumulation approximates it with 69
  // views, so compare with a generous bound and check it is far from the sharp image.
  const double radius = coc_radius_px({0.040, 30.0, test_height}, 0.5, 2.0);
  EXPECT_GT(radius, 3.0);
  const image::Image expected = blur_reference(sharp.value().color, radius);
  EXPECT_GT(image::psnr(gt.value().stack.images[1], expected, 1.0), 30.0);
  EXPECT_LT(image::psnr(gt.value().stack.images[1], sharp.value().color, 1.0), 30.0);
  EXPECT_EQ(gt.value().gpu.views, int(aperture_grid(0.040, 9).size()) * 2);
  test::expect_no_validation_errors();
}

TEST(FocalStack, EveryMethodRendersAPlaneCloseToTheGroundTruth) {
  scene::AssetCache assets;
  const double focus[] = {0.67, 2.0, 4.0};
  Scene truth = plane_scene(0.5f, 8.0f, scene::FocalStackMethod::accum);
  auto gt = focal_renderer().render(truth, assets, scene::Eye::left, focus);
  ASSERT_TRUE(gt) << gt.error().message;
  for (auto method : {scene::FocalStackMethod::five, scene::FocalStackMethod::ddc}) {
    Scene s = plane_scene(0.5f, 8.0f, method);
    auto r = focal_renderer().render(s, assets, scene::Eye::left, focus);
    ASSERT_TRUE(r) << r.error().message;
    for (size_t i = 0; i < 3; ++i)
      EXPECT_GT(image::psnr(r.value().stack.images[i], gt.value().stack.images[i], 1.0), 30.0)
          << "method " << int(method) << " focus " << focus[i];
  }
  test::expect_no_validation_errors();
}

TEST(FocalStack, BadInputGetsAClearError) {
  scene::AssetCache assets;
  Scene s = plane_scene(0.5f, 3.3f, scene::FocalStackMethod::five);
  auto& r = focal_renderer();
  const double outside[] = {6.0};
  auto e1 = r.render(s, assets, scene::Eye::left, outside);
  ASSERT_FALSE(e1);
  EXPECT_NE(e1.error().message.find("outside the MPI range"), std::string::npos);
  const double ok[] = {1.0};
  auto e2 = r.render(s, assets, scene::Eye::right, ok);
  ASSERT_FALSE(e2);
  EXPECT_NE(e2.error().message.find("no RigCamera for the right eye"), std::string::npos);
  Scene stereo = plane_scene(0.5f, 3.3f, scene::FocalStackMethod::stereo);
  auto e3 = r.render(stereo, assets, scene::Eye::left, ok);
  ASSERT_FALSE(e3);
  EXPECT_NE(e3.error().message.find("stereo method needs a RigCamera for the right eye"),
            std::string::npos);
  Scene pinhole = plane_scene(0.5f, 0.0f, scene::FocalStackMethod::five);
  auto e4 = r.render(pinhole, assets, scene::Eye::left, ok);
  ASSERT_FALSE(e4);
  EXPECT_NE(e4.error().message.find("aperture_mm must be positive"), std::string::npos);
  Scene empty;
  empty.registry.emplace<scene::RigCamera>(empty.registry.create());
  auto e5 = r.render(empty, assets, scene::Eye::left, ok);
  ASSERT_FALSE(e5);
  EXPECT_NE(e5.error().message.find("nothing to render"), std::string::npos);
  // 2000 focal images at 1024x602 exceed any device's largest image.
  const std::vector<double> many(2000, 1.0);
  auto e6 = r.render(s, assets, scene::Eye::left, many, 1024, 602);
  ASSERT_FALSE(e6);
  EXPECT_NE(e6.error().message.find("focal images: 2000 images"), std::string::npos)
      << e6.error().message;
  auto e7 = r.render(s, assets, scene::Eye::left, ok, 70000, 10);
  ASSERT_FALSE(e7);
  EXPECT_NE(e7.error().message.find("width must be at most 65535 px, got 70000"),
            std::string::npos)
      << e7.error().message;
  // A 20 m aperture blurs by thousands of pixels: more taps than the filters can hold.
  Scene wide_open = plane_scene(0.5f, 20000.0f, scene::FocalStackMethod::five);
  auto e8 = r.render(wide_open, assets, scene::Eye::left, ok);
  ASSERT_FALSE(e8);
  EXPECT_NE(e8.error().message.find("px radius is wider than the filters support (2048 px)"),
            std::string::npos)
      << e8.error().message;
  test::expect_no_validation_errors();
}

}  // namespace
}  // namespace mrfs::render
