#include <cmath>
#include <optional>

#include <gtest/gtest.h>

#include "engine/image/png_io.h"
#include "engine/render/renderer.h"
#include "engine/scene/gltf_loader.h"
#include "engine/scene/scene_file.h"
#include "tests/render/raster_reference.h"
#include "tests/support/test_support.h"

namespace mrfs::render {
namespace {
namespace fs = std::filesystem;
using scene::Scene;

constexpr int test_width = 128, test_height = 76;

Renderer& renderer() {
  static std::unique_ptr<Renderer> r = [] {
    auto made = Renderer::create(test::gpu_context());
    if (!made) {
      ADD_FAILURE() << made.error().message;
      std::abort();
    }
    return std::move(made.value());
  }();
  return *r;
}

core::Entity add_camera(Scene& s, glm::vec3 position, scene::Eye eye = scene::Eye::left) {
  const core::Entity cam = s.registry.create();
  s.registry.emplace<scene::Transform>(cam, core::null_entity, position);
  s.registry.emplace<scene::RigCamera>(cam, eye);
  return cam;
}

core::Entity add_shape(Scene& s, const std::string& shape, glm::vec3 at, glm::vec3 scale,
                       glm::vec4 color, bool phantom = false) {
  const core::Entity e = s.registry.create();
  s.registry.emplace<scene::Transform>(e, core::null_entity, at, glm::quat(1, 0, 0, 0), scale);
  s.registry.emplace<scene::Mesh>(e, "builtin:" + shape, 0);
  s.registry.emplace<scene::Material>(e, color);
  if (phantom)
    s.registry.emplace<scene::PhantomOccluder>(e);
  else
    s.registry.emplace<scene::VirtualContent>(e);
  return e;
}

RenderedView render_scene(Scene& s, core::Entity cam, const image::Image* background = nullptr) {
  scene::AssetCache assets;
  auto view = camera_view(s, cam, test_width, test_height);
  EXPECT_TRUE(view) << view.error().message;
  auto r = renderer().render(s, assets, view.value(), background);
  EXPECT_TRUE(r) << r.error().message;
  return r ? std::move(r.value()) : RenderedView{};
}

double coverage(const image::Image& color) {
  size_t n = 0;
  for (size_t i = 3; i < color.pixels.size(); i += 4) n += color.pixels[i] > 0 ? 1 : 0;
  return double(n) / double(color.width * color.height);
}

TEST(Raster, PlaneDepthIsLinearMetresAndEmptyIsInfinite) {
  Scene s;
  add_shape(s, "plane", {0, 0, -2.0f}, {0.5f, 0.5f, 1}, {1, 0, 0, 1});
  const RenderedView v = render_scene(s, add_camera(s, {0, 0, 0}));
  ASSERT_FALSE(v.color.empty());
  // Centre: the red plane at 2 m, lit; corner: nothing.
  EXPECT_NEAR(v.depth.at(64, 38, 0), 2.0f, 1e-3f);
  EXPECT_FLOAT_EQ(v.color.at(64, 38, 3), 1.0f);
  EXPECT_GT(v.color.at(64, 38, 0), 0.3f);
  EXPECT_FLOAT_EQ(v.color.at(64, 38, 1), 0.0f);
  EXPECT_TRUE(std::isinf(v.depth.at(0, 0, 0)));
  EXPECT_FLOAT_EQ(v.color.at(0, 0, 3), 0.0f);
  EXPECT_GT(v.raster_gpu_ms, 0.0);
  test::expect_no_validation_errors();
}

TEST(Raster, PhantomOccluderWritesDepthOnlyAndHidesContentBehindIt) {
  Scene s;
  add_shape(s, "plane", {0, 0, -3.0f}, {4, 4, 1}, {0, 1, 0, 1});
  add_shape(s, "box", {0, 0, -1.0f}, {0.1f, 0.1f, 0.1f}, {1, 1, 1, 1}, /*phantom=*/true);
  const RenderedView v = render_scene(s, add_camera(s, {0, 0, 0}));
  // Centre: the phantom's front face at 0.95 m; no colour, no alpha.
  EXPECT_NEAR(v.depth.at(64, 38, 0), 0.95f, 1e-3f);
  for (int c = 0; c < 4; ++c) EXPECT_FLOAT_EQ(v.color.at(64, 38, c), 0.0f);
  // Beside the phantom: the green plane at 3 m.
  EXPECT_NEAR(v.depth.at(10, 38, 0), 3.0f, 1e-3f);
  EXPECT_FLOAT_EQ(v.color.at(10, 38, 3), 1.0f);
  EXPECT_GT(v.color.at(10, 38, 1), 0.3f);
  test::expect_no_validation_errors();
}

TEST(Raster, BlendedSurfacesAreComposedPremultiplied) {
  Scene s;
  add_shape(s, "plane", {0, 0, -3.0f}, {4, 4, 1}, {0, 0, 1, 1});
  const core::Entity glass = add_shape(s, "plane", {0, 0, -1.0f}, {2, 2, 1}, {1, 0, 0, 0.5f});
  s.registry.get<scene::Material>(glass).alpha_mode = scene::AlphaMode::blend;
  const RenderedView v = render_scene(s, add_camera(s, {0, 0, 0}));
  // over: alpha 0.5 + 0.5 * 1; red carries 0.5 * lit red, blue half of the lit blue behind.
  EXPECT_NEAR(v.color.at(64, 38, 3), 1.0f, 1e-5f);
  EXPECT_GT(v.color.at(64, 38, 0), 0.1f);
  EXPECT_GT(v.color.at(64, 38, 2), 0.1f);
  EXPECT_NEAR(v.depth.at(64, 38, 0), 1.0f, 1e-3f) << "the nearest surface, blended too, gives depth";
  test::expect_no_validation_errors();
}

TEST(Raster, ANewAssetCacheGetsItsOwnGpuCopies) {
  // Two caches loading the same-sized texture files in the same order: the second likely
  // reuses the first's addresses, which the renderer's GPU copies are keyed by.
  const auto dir = test::temp_dir();
  for (auto [name, color] : {std::pair{"red.png", glm::vec3(1, 0, 0)},
                             std::pair{"blue.png", glm::vec3(0, 0, 1)}}) {
    image::Image img(4, 4, 3);
    for (int i = 0; i < 16; ++i)
      for (int c = 0; c < 3; ++c) img.pixels[size_t(i * 3 + c)] = color[c];
    ASSERT_TRUE(image::write_png(dir / name, img, image::PngEncoding::raw));
  }
  std::optional<scene::AssetCache> assets;
  for (const char* name : {"red.png", "blue.png"}) {
    Scene s;
    s.folder = dir;
    const core::Entity plane = add_shape(s, "plane", {0, 0, -1.0f}, {2, 2, 1}, {1, 1, 1, 1});
    s.registry.get<scene::Material>(plane).base_color_texture = name;
    const core::Entity cam = add_camera(s, {0, 0, 0});
    assets.reset();
    assets.emplace();
    auto view = camera_view(s, cam, test_width, test_height);
    ASSERT_TRUE(view);
    auto r = renderer().render(s, *assets, view.value(), nullptr);
    ASSERT_TRUE(r) << r.error().message;
    const bool red = std::string(name) == "red.png";
    EXPECT_EQ(r.value().color.at(64, 38, 0) > 0.1f, red) << name;
    EXPECT_EQ(r.value().color.at(64, 38, 2) > 0.1f, !red) << name;
  }
  scene::AssetCache other;
  EXPECT_NE(other.id(), assets->id());
  test::expect_no_validation_errors();
}

TEST(Raster, AlphaModesFollowGltf) {
  Scene s;
  // Left: opaque ignores alpha. Middle: mask below the cutoff vanishes. Right: mask above it
  // is opaque.
  const glm::vec4 translucent{1, 1, 1, 0.3f}, mostly{1, 1, 1, 0.7f};
  add_shape(s, "plane", {-0.5f, 0, -2.0f}, {0.3f, 0.3f, 1}, translucent);
  const core::Entity hidden = add_shape(s, "plane", {0, 0, -2.0f}, {0.3f, 0.3f, 1}, translucent);
  const core::Entity shown = add_shape(s, "plane", {0.5f, 0, -2.0f}, {0.3f, 0.3f, 1}, mostly);
  s.registry.get<scene::Material>(hidden).alpha_mode = scene::AlphaMode::mask;
  s.registry.get<scene::Material>(shown).alpha_mode = scene::AlphaMode::mask;
  const RenderedView v = render_scene(s, add_camera(s, {0, 0, 0}));
  // f = 38 / tan(15 deg) = 141.8 px: the 0.3 m planes at +-0.5 m, 2 m away, span 18..39 and
  // 89..110 px.
  const int left = 64 - 32, right = 64 + 32;
  EXPECT_FLOAT_EQ(v.color.at(left, 38, 3), 1.0f);
  EXPECT_FLOAT_EQ(v.color.at(64, 38, 3), 0.0f);
  EXPECT_TRUE(std::isinf(v.depth.at(64, 38, 0))) << "discarded fragments write no depth";
  EXPECT_FLOAT_EQ(v.color.at(right, 38, 3), 1.0f);
  test::expect_no_validation_errors();
}

TEST(Raster, MaterialTextureFromFileAndMissingTextureError) {
  const auto dir = test::temp_dir();
  image::Image green(4, 4, 3, 0.0f);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) green.at(x, y, 1) = 1.0f;
  ASSERT_TRUE(image::write_png(dir / "green.png", green, image::PngEncoding::raw));
  Scene s;
  s.folder = dir;
  const core::Entity plane = add_shape(s, "plane", {0, 0, -2.0f}, {1, 1, 1}, {1, 1, 1, 1});
  s.registry.get<scene::Material>(plane).base_color_texture = "green.png";
  const core::Entity cam = add_camera(s, {0, 0, 0});
  const RenderedView v = render_scene(s, cam);
  EXPECT_GT(v.color.at(64, 38, 1), 0.3f);
  EXPECT_FLOAT_EQ(v.color.at(64, 38, 0), 0.0f);
  s.registry.get<scene::Material>(plane).base_color_texture = "missing.png";
  scene::AssetCache assets;
  auto r =
      renderer().render(s, assets, camera_view(s, cam, test_width, test_height).value(), nullptr);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("Material.base_color_texture"), std::string::npos);
  EXPECT_NE(r.error().message.find("missing.png"), std::string::npos);
  test::expect_no_validation_errors();
}

TEST(Raster, BackFacesAreCulledAndFrontFacesDrawn) {
  Scene s;
  add_shape(s, "box", {0, 0, -2.0f}, {0.5f, 0.5f, 0.5f}, {1, 1, 1, 1});
  const RenderedView outside = render_scene(s, add_camera(s, {0, 0, 0}));
  EXPECT_NEAR(outside.depth.at(64, 38, 0), 1.75f, 1e-3f) << "the near face is drawn";
  Scene inside_scene;
  add_shape(inside_scene, "box", {0, 0, 0}, {1, 1, 1}, {1, 1, 1, 1});
  const RenderedView inside = render_scene(inside_scene, add_camera(inside_scene, {0, 0, 0}));
  EXPECT_EQ(coverage(inside.color), 0.0) << "from inside every face is a back face";
  test::expect_no_validation_errors();
}

TEST(Composite, MatchesTheCpuReference) {
  Scene s;
  add_shape(s, "sphere", {0, 0, -1.5f}, {0.6f, 0.6f, 0.6f}, {1, 0.5f, 0.2f, 1});
  const core::Entity glass =
      add_shape(s, "plane", {0.2f, 0, -1.0f}, {0.3f, 0.3f, 1}, {0, 0.5f, 1, 0.4f});
  s.registry.get<scene::Material>(glass).alpha_mode = scene::AlphaMode::blend;
  image::Image bg(200, 100, 3);  // another aspect: cover-fitted
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 200; ++x)
      for (int c = 0; c < 3; ++c) bg.at(x, y, c) = float((x * (c + 1) + y) % 97) / 97.0f;
  const RenderedView v = render_scene(s, add_camera(s, {0, 0, 0}), &bg);
  ASSERT_FALSE(v.composite.empty());
  const image::Image fitted = image::resize_cover(bg, test_width, test_height);
  double worst = 0;
  for (int y = 0; y < test_height; ++y)
    for (int x = 0; x < test_width; ++x) {
      for (int c = 0; c < 3; ++c) {
        const float expected = v.color.at(x, y, c) + (1 - v.color.at(x, y, 3)) * fitted.at(x, y, c);
        worst = std::max(worst, double(std::abs(v.composite.at(x, y, c) - expected)));
      }
      EXPECT_FLOAT_EQ(v.composite.at(x, y, 3), 1.0f);
    }
  EXPECT_LT(worst, 1e-5);
  test::expect_no_validation_errors();
}

// The raster pass against the plain C++ reference: coverage and linear depth of a box, a
// sphere and a tilted double-sided plane, overlapping in depth.
TEST(Raster, MatchesTheCpuReferenceRasterizer) {
  Scene s;
  const core::Entity box =
      add_shape(s, "box", {-0.3f, 0.05f, -1.6f}, {0.4f, 0.3f, 0.5f}, {1, 1, 1, 1});
  s.registry.get<scene::Transform>(box).rotation =
      glm::angleAxis(0.6f, glm::normalize(glm::vec3(1, 2, 0)));
  add_shape(s, "sphere", {0.15f, -0.05f, -2.0f}, {0.7f, 0.7f, 0.7f}, {1, 1, 1, 1});
  const core::Entity plane =
      add_shape(s, "plane", {0.35f, 0.1f, -1.2f}, {0.5f, 0.4f, 1}, {1, 1, 1, 1});
  s.registry.get<scene::Transform>(plane).rotation =
      glm::angleAxis(2.2f, glm::vec3(0, 1, 0));  // back side
  const core::Entity cam = add_camera(s, {0.02f, 0.01f, 0});
  auto view = camera_view(s, cam, test_width, test_height);
  ASSERT_TRUE(view);

  std::vector<test::WorldTriangle> triangles;
  std::vector<core::Entity> owners;  // triangle owner k is owners[k - 1]
  scene::AssetCache assets;
  s.registry.view<scene::Mesh>().each([&](core::Entity e, scene::Mesh& mesh) {
    owners.push_back(e);
    const glm::mat4 world = scene::world_matrix(s.registry, e);
    auto resolved = assets.resolve(s, mesh);
    ASSERT_TRUE(resolved);
    for (const auto& p : resolved.value().mesh->primitives)
      for (size_t i = 0; i + 2 < p.indices.size(); i += 3) {
        test::WorldTriangle t;
        for (int k = 0; k < 3; ++k)
          t.v[k] = glm::vec3(world * glm::vec4(p.vertices[p.indices[i + k]].position, 1));
        t.double_sided = p.material.double_sided;
        t.owner = float(owners.size());
        triangles.push_back(t);
      }
  });
  const test::ReferenceRaster expected = test::reference_raster(triangles, view.value());
  const RenderedView v = render_scene(s, cam);
  auto ids = renderer().entity_ids(test_width, test_height);
  ASSERT_TRUE(ids) << ids.error().message;
  size_t agree = 0, both = 0, covered = 0, same_entity = 0;
  double worst_depth = 0;
  for (int y = 0; y < test_height; ++y)
    for (int x = 0; x < test_width; ++x) {
      const bool gpu = v.color.at(x, y, 3) > 0, cpu = expected.coverage.at(x, y, 0) > 0;
      agree += gpu == cpu ? 1 : 0;
      covered += cpu ? 1 : 0;
      if (gpu && cpu) {
        ++both;
        const core::Entity owner = owners[size_t(expected.owner.at(x, y, 0)) - 1];
        same_entity += ids.value().at(x, y) == owner ? 1 : 0;
        worst_depth = std::max(worst_depth,
                               double(std::abs(v.depth.at(x, y, 0) - expected.depth.at(x, y, 0))));
      }
    }
  const double pixels = double(test_width * test_height);
  EXPECT_GT(covered, size_t(pixels * 0.2)) << "the scene must cover a good part of the view";
  // Edge pixels whose centre lies within rounding of an edge may differ (fill rules).
  EXPECT_GE(double(agree) / pixels, 0.995);
  EXPECT_LT(worst_depth, 1e-3) << "linear depth in metres";
  // The entity ids for picking: the nearest surface's entity (edges between two may differ).
  EXPECT_GE(double(same_entity) / double(both), 0.995);
  EXPECT_TRUE(ids.value().at(0, 0).is_null() || expected.coverage.at(0, 0, 0) > 0);
  EXPECT_TRUE(ids.value().at(-1, 5).is_null());  // outside the image
  test::expect_no_validation_errors();
}

// The demo scene's virtual content from the left camera, without its capture.
TEST(Golden, DemoSceneLeftEye) {
  auto s = scene::load_scene(test::source_dir() / "content/demo/desk.mrscene");
  ASSERT_TRUE(s) << s.error().message;
  const core::Entity cam = find_camera(s.value(), scene::Eye::left);
  const RenderedView v = render_scene(s.value(), cam);
  image::Image straight = v.color;
  for (size_t i = 0; i < straight.pixels.size(); i += 4) {
    const float a = straight.pixels[i + 3];
    for (int c = 0; c < 3; ++c)
      straight.pixels[i + c] = a > 0 ? image::linear_to_srgb(straight.pixels[i + c] / a) : 0.0f;
  }
  test::expect_matches_golden(straight, "demo_left_128x76");
  EXPECT_GT(coverage(v.color), 0.1);
  test::expect_no_validation_errors();
}

// Every model of the shared data set renders: framed from its bounding box, it covers pixels.
class ModelRender : public ::testing::TestWithParam<fs::path> {};

TEST_P(ModelRender, CoversPixelsWithFiniteDepth) {
  auto model = scene::load_gltf(GetParam());
  ASSERT_TRUE(model) << model.error().message;
  Scene s;
  s.folder = GetParam().parent_path();
  ASSERT_TRUE(scene::import_gltf(s, model.value(), GetParam().filename().string(), "model"));
  glm::vec3 lo(1e30f), hi(-1e30f);
  s.registry.view<scene::Mesh>().each([&](core::Entity e, scene::Mesh& mesh) {
    const glm::mat4 world = scene::world_matrix(s.registry, e);
    const auto& m = model.value().meshes[size_t(model.value().nodes[size_t(mesh.node)].mesh)];
    for (const auto& p : m.primitives)
      for (const auto& v : p.vertices) {
        const glm::vec3 w = glm::vec3(world * glm::vec4(v.position, 1));
        lo = glm::min(lo, w);
        hi = glm::max(hi, w);
      }
  });
  const glm::vec3 centre = 0.5f * (lo + hi);
  const float radius = std::max(0.5f * glm::length(hi - lo), 1e-3f);
  const RenderedView v = render_scene(s, add_camera(s, centre + glm::vec3(0, 0, 3.0f * radius)));
  const double covered = coverage(v.color);
  EXPECT_GT(covered, 0.0) << GetParam();
  for (int y = 0; y < test_height; ++y)
    for (int x = 0; x < test_width; ++x)
      if (v.color.at(x, y, 3) > 0) {
        ASSERT_TRUE(std::isfinite(v.depth.at(x, y, 0)));
      }
  test::expect_no_validation_errors();
}

INSTANTIATE_TEST_SUITE_P(Data, ModelRender, ::testing::ValuesIn(test::shared_models()),
                         [](const auto& info) { return test::model_test_name(info.param); });

}  // namespace
}  // namespace mrfs::render
