// The viewport's preview, offscreen: what the editor shows through a rig camera over the
// capture, the focus preview, the headset view, and scripts that look at them.
#include <fstream>

#include <glm/gtc/constants.hpp>
#include <glm/gtc/quaternion.hpp>

#include <gtest/gtest.h>

#include "editor/preview/preview.h"
#include "engine/image/metrics.h"
#include "engine/image/png_io.h"
#include "engine/render/view.h"
#include "runtime/pipeline/bundle.h"
#include "runtime/pipeline/capture_sweep.h"
#include "runtime/pipeline/mixing.h"
#include "runtime/pipeline/mr_stack.h"
#include "tests/pipeline/demo_fixture.h"
#include "tests/support/test_support.h"

namespace mrfs::editor {
namespace {
namespace fs = std::filesystem;

double mean_abs_difference(const image::Image& a, const image::Image& b) {
  EXPECT_TRUE(a.same_shape(b));
  if (!a.same_shape(b)) return 1e9;
  double sum = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) sum += std::abs(a.pixels[i] - b.pixels[i]);
  return sum / double(a.pixels.size());
}

// The demo scene over the small test capture, open, with a preview of it at w x h.
struct OverSmallCapture {
  Document doc;
  std::unique_ptr<Preview> preview;
  OverSmallCapture(const fs::path& dir, int w, int h) {
    EXPECT_TRUE(doc.open(test::make_demo_over_small_capture(dir)));
    auto made = Preview::create(test::gpu_context(), {.width_px = w, .height_px = h});
    EXPECT_TRUE(made) << (made ? "" : made.error().message);
    if (made) preview = std::move(made.value());
  }
};

TEST(Preview, TheFocusPreviewIsTheMrStackImageAtThatFocus) {
  const fs::path dir = test::temp_dir();
  OverSmallCapture demo(dir, 64, 38);
  ASSERT_TRUE(demo.preview) << "no preview";
  Document& doc = demo.doc;
  Preview& p = *demo.preview;
  ASSERT_TRUE(p.seek(doc, 4));
  p.set_focus(3.0);
  auto near = p.render(doc);
  ASSERT_TRUE(near) << near.error().message;
  // The same image made stage by stage: the sweep holding frame 4, mixed at 3 D.
  auto capture = rig::load_capture(dir / "content/captures/keyboard");
  ASSERT_TRUE(capture);
  auto sweep = pipeline::capture_sweep(test::gpu_context(), capture.value(), 4,
                                       motion::FlowMethod::none, 64, 38);
  ASSERT_TRUE(sweep) << sweep.error().message;
  auto renderers = pipeline::make_renderers(test::gpu_context());
  ASSERT_TRUE(renderers);
  scene::AssetCache assets;
  const double focus[] = {3.0};
  auto mixed = pipeline::mix_mr_stack(renderers.value().passes(), doc.scene(), assets,
                                      scene::Eye::left, sweep.value().stack, focus, 64, 38,
                                      sweep.value().depth_m.empty() ? nullptr : &sweep.value().depth_m);
  ASSERT_TRUE(mixed) << mixed.error().message;
  EXPECT_LT(mean_abs_difference(near.value(), image::to_rgb(mixed.value().stack.images[0])), 1e-6);
  // Another focus is another image; the all-in-focus composite another still.
  p.set_focus(0.5);
  auto far = p.render(doc);
  ASSERT_TRUE(far);
  EXPECT_GT(mean_abs_difference(near.value(), far.value()), 1e-3);
  p.set_focus(std::nullopt);
  auto sharp = p.render(doc);
  ASSERT_TRUE(sharp);
  EXPECT_EQ(sharp.value().width, 64);
  test::expect_no_validation_errors();
}

TEST(Preview, EditsShowAtOnceAndTheHeadsetViewShowsPanelsAndThePerceivedImage) {
  const fs::path dir = test::temp_dir();
  OverSmallCapture demo(dir, 64, 38);
  ASSERT_TRUE(demo.preview) << "no preview";
  Document& doc = demo.doc;
  Preview& p = *demo.preview;
  auto before = p.render(doc);
  ASSERT_TRUE(before) << before.error().message;
  ASSERT_TRUE(doc.set_field_json(doc.find("grey box (1.2 m)"), "Transform.translation", "[0.3, 0, -1.2]"));
  auto after = p.render(doc);
  ASSERT_TRUE(after);
  EXPECT_GT(mean_abs_difference(before.value(), after.value()), 1e-3);

  p.set_view(ViewMode::headset);
  p.set_focus(1.5);
  auto headset = p.render(doc);
  ASSERT_TRUE(headset) << headset.error().message;
  auto layout = pipeline::scene_display_layout(doc.scene());
  ASSERT_TRUE(layout && layout.value());
  const int panels = layout.value()->panels;
  EXPECT_EQ(headset.value().width, (panels + 1) * 64 + panels * 4);  // panels, then the view
  EXPECT_EQ(headset.value().height, 38);
  // A tracker error moves the volume: other panels.
  p.settings().tracker_error_D = 0.4;
  auto erring = p.render(doc);
  ASSERT_TRUE(erring);
  EXPECT_GT(mean_abs_difference(headset.value(), erring.value()), 1e-4);
  test::expect_no_validation_errors();
}

TEST(Preview, TheRealDepthOverlayShowsWhereThePhantomIsAndFollowsIt) {
  const fs::path dir = test::temp_dir();
  OverSmallCapture demo(dir, 64, 38);
  ASSERT_TRUE(demo.preview) << "no preview";
  Document& doc = demo.doc;
  Preview& p = *demo.preview;
  p.set_view(ViewMode::real_depth);
  auto before = p.render(doc);
  ASSERT_TRUE(before) << before.error().message;
  const core::Entity hand = doc.find("phantom: hand (0.28 m)");
  ASSERT_TRUE(doc.set_field_json(hand, "Transform.translation", "[0.05, 0.04, -0.28]"));
  auto moved = p.render(doc);
  ASSERT_TRUE(moved);
  EXPECT_GT(mean_abs_difference(before.value(), moved.value()), 1e-3);
  // Without any phantom the scene's phantom depth cannot be made: the overlay says so.
  ASSERT_TRUE(doc.remove_component(hand, "PhantomOccluder"));
  auto none = p.render(doc);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("hantom"), std::string::npos) << none.error().message;
  test::expect_no_validation_errors();
}

image::Image srgb(const image::Image& linear) {
  image::Image out = linear;
  for (float& v : out.pixels) v = image::linear_to_srgb(std::clamp(v, 0.0f, 1.0f));
  return out;
}

// What the viewport shows, against reviewed goldens (tests/golden/editor_*.png; tolerance:
// 99.5 % of the values within 2/255, mean difference under 0.5/255): the view over the capture,
// the focus preview near and far, the headset view.
TEST(Preview, TheViewportMatchesItsGoldens) {
  const fs::path dir = test::temp_dir();
  OverSmallCapture demo(dir, 128, 76);
  ASSERT_TRUE(demo.preview) << "no preview";
  Document& doc = demo.doc;
  Preview& p = *demo.preview;
  ASSERT_TRUE(p.seek(doc, 4));
  auto look = [&](const char* golden) {
    auto image = p.render(doc);
    ASSERT_TRUE(image) << image.error().message;
    test::expect_matches_golden(srgb(image.value()), golden);
  };
  look("editor_viewport_128x76");
  p.set_focus(3.0);
  look("editor_focus_3D_128x76");
  p.set_focus(0.5);
  look("editor_focus_0.5D_128x76");
  p.set_view(ViewMode::headset);
  p.set_focus(1.5);
  look("editor_headset_128x76");
  test::expect_no_validation_errors();
}

// The free camera orbits its target and draws the rig's frusta (left cyan, right magenta) and
// the display volume (yellow); framing an entity looks at it.
TEST(Preview, TheFreeCameraShowsTheRigAndTheDisplayVolumeAndFramesTheSelection) {
  const fs::path dir = test::temp_dir();
  OverSmallCapture demo(dir, 128, 76);
  ASSERT_TRUE(demo.preview) << "no preview";
  Document& doc = demo.doc;
  Preview& p = *demo.preview;
  p.set_view(ViewMode::free);
  auto a = p.render(doc);
  ASSERT_TRUE(a) << a.error().message;
  auto count = [](const image::Image& img, glm::vec3 c) {
    int n = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x)
        n += img.at(x, y, 0) == c.x && img.at(x, y, 1) == c.y && img.at(x, y, 2) == c.z;
    return n;
  };
  EXPECT_GT(count(a.value(), {0, 1, 1}), 20);           // the left camera's frustum
  EXPECT_GT(count(a.value(), {1, 0, 1}), 20);           // the right camera's
  EXPECT_GT(count(a.value(), {1, 0.85f, 0.1f}), 20);    // the display volume
  p.orbit().yaw_deg += 60.0f;
  auto b = p.render(doc);
  ASSERT_TRUE(b);
  EXPECT_GT(mean_abs_difference(a.value(), b.value()), 1e-3);
  p.frame_entity(doc, doc.find("golden sphere (4.5 m)"));
  EXPECT_NEAR(p.orbit().target.z, -4.5f, 1e-4);
  test::expect_no_validation_errors();
}

// The translate gizmo: a handle dragged its own length moves the selection by the handle's
// length along that axis, snapping rounds, and one drag is one undo step.
TEST(Preview, TheGizmoMovesTheSelectionAlongTheDraggedAxis) {
  const fs::path dir = test::temp_dir();
  OverSmallCapture demo(dir, 128, 76);
  ASSERT_TRUE(demo.preview) << "no preview";
  Document& doc = demo.doc;
  Preview& p = *demo.preview;
  p.set_view(ViewMode::free);
  EXPECT_FALSE(p.gizmo(doc));  // nothing selected
  const core::Entity box = doc.find("grey box (1.2 m)");
  ASSERT_TRUE(doc.select(box));
  p.frame_entity(doc, box);
  const auto g = p.gizmo(doc);
  ASSERT_TRUE(g);
  const glm::vec3 from = doc.scene().registry.get<scene::Transform>(box).translation;
  EXPECT_EQ(p.gizmo_handle_at(doc, g->tip_px[0], 3.0f), 0);
  EXPECT_EQ(p.gizmo_handle_at(doc, g->tip_px[1], 3.0f), 1);
  EXPECT_FALSE(p.begin_gizmo_drag(doc, g->origin_px + glm::vec2(40, 40), 3.0f));  // off the handles
  const size_t steps = doc.history().size();
  const glm::vec2 along_x = g->tip_px[0] - g->origin_px;
  const auto drag_x = p.begin_gizmo_drag(doc, g->tip_px[0], 3.0f);
  ASSERT_TRUE(drag_x);
  EXPECT_EQ(drag_x->axis, 0);
  ASSERT_TRUE(p.drag_gizmo(doc, *drag_x, 0.5f * along_x, 0.0f, "drag 1"));
  ASSERT_TRUE(p.drag_gizmo(doc, *drag_x, along_x, 0.0f, "drag 1"));
  glm::vec3 now = doc.scene().registry.get<scene::Transform>(doc.find("grey box (1.2 m)")).translation;
  EXPECT_NEAR(now.x - from.x, g->axis_local[0].x, 1e-4);  // the handle's length
  EXPECT_FLOAT_EQ(now.y, from.y);
  EXPECT_FLOAT_EQ(now.z, from.z);
  EXPECT_EQ(doc.history().size(), steps + 1);
  const auto moved = p.gizmo(doc);  // where the handles are now
  ASSERT_TRUE(moved);
  const auto drag_z = p.begin_gizmo_drag(doc, moved->tip_px[2], 3.0f);
  ASSERT_TRUE(drag_z);
  ASSERT_TRUE(p.drag_gizmo(doc, *drag_z, 0.3f * (moved->tip_px[2] - moved->origin_px), 0.1f, "drag 2"));
  now = doc.scene().registry.get<scene::Transform>(doc.find("grey box (1.2 m)")).translation;
  EXPECT_NEAR(std::fmod(std::abs(now.z) + 1e-5, 0.1), 0.0, 1e-4);  // snapped to 0.1 m
  auto image = p.render(doc);
  ASSERT_TRUE(image) << image.error().message;
  ASSERT_TRUE(doc.undo());
  ASSERT_TRUE(doc.undo());
  EXPECT_EQ(doc.scene().registry.get<scene::Transform>(doc.find("grey box (1.2 m)")).translation, from);
  test::expect_no_validation_errors();
}

// Rotate: dragging along the z ring by its on-screen length of a quarter turn turns the
// selection 90 degrees about z, snapping rounds to 15 degrees; scale: dragging the x handle its
// own length doubles the x scale.
TEST(Preview, TheGizmoRotatesAndScalesTheSelection) {
  const fs::path dir = test::temp_dir();
  OverSmallCapture demo(dir, 128, 76);
  ASSERT_TRUE(demo.preview) << "no preview";
  Document& doc = demo.doc;
  Preview& p = *demo.preview;
  p.set_view(ViewMode::free);
  p.orbit().yaw_deg = 0.0f;  // looking down -z: the z ring faces the camera
  p.orbit().pitch_deg = 0.0f;
  const core::Entity box = doc.find("grey box (1.2 m)");
  ASSERT_TRUE(doc.select(box));
  p.frame_entity(doc, box);
  const scene::Transform before = doc.scene().registry.get<scene::Transform>(box);

  p.set_gizmo_mode(GizmoMode::rotate);
  const auto g = p.gizmo(doc);
  ASSERT_TRUE(g);
  const auto& ring = g->ring_px[2];
  ASSERT_GT(ring.size(), 8u);
  const glm::vec2 grab = 0.5f * (ring[0] + ring[1]);  // on the +x side of the ring
  const auto drag = p.begin_gizmo_drag(doc, grab, 3.0f);
  ASSERT_TRUE(drag);
  EXPECT_EQ(drag->axis, 2);
  const glm::vec2 tangent = glm::normalize(ring[1] - ring[0]);
  const float quarter_px = 0.25f * 2.0f * glm::pi<float>() * glm::length(ring[1] - ring[0]) *
                           float(ring.size() - 1) / (2.0f * glm::pi<float>());
  ASSERT_TRUE(p.drag_gizmo(doc, *drag, quarter_px * tangent, 0.0f, "turn"));
  glm::quat turned = doc.scene().registry.get<scene::Transform>(box).rotation;
  const glm::vec3 x_now = glm::mat3_cast(turned) * glm::inverse(glm::mat3_cast(before.rotation)) *
                          glm::vec3(1, 0, 0);
  EXPECT_NEAR(x_now.x, 0.0f, 1e-3);  // +x turned onto +y: 90 degrees about +z
  EXPECT_NEAR(x_now.y, 1.0f, 1e-3);
  ASSERT_TRUE(p.drag_gizmo(doc, *drag, 0.4f * quarter_px * tangent, 15.0f, "turn"));  // 36 -> 30
  turned = doc.scene().registry.get<scene::Transform>(box).rotation;
  const float degrees = glm::degrees(glm::angle(turned * glm::inverse(before.rotation)));
  EXPECT_NEAR(degrees, 30.0f, 0.05f);
  EXPECT_EQ(doc.scene().registry.get<scene::Transform>(box).translation, before.translation);

  p.set_gizmo_mode(GizmoMode::scale);
  const auto s = p.gizmo(doc);
  ASSERT_TRUE(s);
  const auto stretch = p.begin_gizmo_drag(doc, s->tip_px[0], 3.0f);
  ASSERT_TRUE(stretch);
  ASSERT_TRUE(p.drag_gizmo(doc, *stretch, s->tip_px[0] - s->origin_px, 0.0f, "stretch"));
  const glm::vec3 scale = doc.scene().registry.get<scene::Transform>(box).scale;
  EXPECT_NEAR(scale.x, 2.0f * before.scale.x, 1e-3);
  EXPECT_FLOAT_EQ(scale.y, before.scale.y);
  auto image = p.render(doc);  // the scale handles: squares at the tips
  ASSERT_TRUE(image) << image.error().message;
  ASSERT_TRUE(doc.undo());  // one step per drag
  ASSERT_TRUE(doc.undo());
  EXPECT_EQ(doc.scene().registry.get<scene::Transform>(box).rotation, before.rotation);
  EXPECT_EQ(doc.scene().registry.get<scene::Transform>(box).scale, before.scale);
  test::expect_no_validation_errors();
}

// Picking reads the raster pass's entity ids: the middle of an entity's projection picks it,
// an empty corner picks nothing, in the rig camera's view and in the free view.
TEST(Preview, AClickPicksTheEntityUnderIt) {
  const fs::path dir = test::temp_dir();
  OverSmallCapture demo(dir, 128, 76);
  ASSERT_TRUE(demo.preview) << "no preview";
  Document& doc = demo.doc;
  Preview& p = *demo.preview;
  // The entity that draws: the mesh under the "grey box (1.2 m)" group.
  core::Entity box;
  const core::Entity group = doc.find("grey box (1.2 m)");
  doc.scene().registry.view<scene::Mesh>().each([&](core::Entity e, scene::Mesh&) {
    if (doc.scene().registry.get<scene::Transform>(e).parent == group) box = e;
  });
  ASSERT_FALSE(box.is_null());
  for (ViewMode view : {ViewMode::left, ViewMode::free}) {
    p.set_view(view);
    if (view == ViewMode::free) p.frame_entity(doc, box);
    // Where the box's centre lands: the free view is centred on it.
    const glm::mat4 world = scene::world_matrix(doc.scene().registry, box);
    const core::Entity left = render::find_camera(doc.scene(), scene::Eye::left);
    auto rig = render::camera_view(doc.scene(), left, 128, 76);
    ASSERT_TRUE(rig);
    const glm::vec2 centre = view == ViewMode::free ? glm::vec2(64, 38) : [&] {
      const glm::vec4 c = rig.value().projection * rig.value().view * world[3];
      return glm::vec2((c.x / c.w * 0.5f + 0.5f) * 128, (c.y / c.w * 0.5f + 0.5f) * 76);
    }();
    auto picked = p.pick(doc, centre);
    ASSERT_TRUE(picked) << picked.error().message;
    EXPECT_EQ(picked.value(), box) << "view " << int(view);
  }
  p.set_view(ViewMode::free);
  p.orbit().distance_m = 0.5f;
  p.orbit().target = glm::vec3(0.0f, 50.0f, 0.0f);  // looking at the empty sky
  auto nothing = p.pick(doc, {2, 2});
  ASSERT_TRUE(nothing) << nothing.error().message;
  EXPECT_TRUE(nothing.value().is_null());
  p.set_view(ViewMode::headset);
  EXPECT_FALSE(p.pick(doc, {2, 2}));  // nothing to pick there: an error, not a guess
  test::expect_no_validation_errors();
}

TEST(Preview, ScriptsLookThroughTheViewportHeadless) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  std::ofstream(dir / "look.txt") << "open " << scene.string() << "\n"
                                     "capture-seek 2\ncapture-play 3\n"
                                     "screenshot " << (dir / "left.png").string() << "\n"
                                     "focus 3\nscreenshot " << (dir / "near.png").string() << "\n"
                                     "view right\nscreenshot " << (dir / "right_near.png").string() << "\n"
                                     "view headset\nfocus 1.5\nscreenshot " << (dir / "headset.png").string() << "\n";
  std::string out;
  ASSERT_EQ(test::run_command("MRFS_VALIDATION=1 " + std::string(MRFS_EDITOR_BINARY) +
                                  " --script " + (dir / "look.txt").string() +
                                  " --headless --size 64x38", out),
            0)
      << out;
  for (const char* f : {"left.png", "near.png", "right_near.png", "headset.png"}) {
    auto png = image::read_png(dir / f, image::PngEncoding::srgb);
    ASSERT_TRUE(png) << f;
    EXPECT_EQ(png.value().height, 38) << f;
  }
  std::ofstream(dir / "free.txt") << "open " << scene.string() << "\nview sideways\n";
  EXPECT_NE(test::run_command(std::string(MRFS_EDITOR_BINARY) + " --script " +
                                  (dir / "free.txt").string() + " --headless", out),
            0);
  EXPECT_NE(out.find("free.txt:2: view: 'sideways' is not"), std::string::npos) << out;
}

// content/editor/build_demo.txt: the demo scene built from an empty one, previewed, saved,
// bundled and deployed, as the README shows it (here over the small test capture).
TEST(EditorScript, TheDemoSceneIsBuiltFromNothingPreviewedSavedAndDeployed) {
  const fs::path dir = test::temp_dir();
  (void)test::make_demo_over_small_capture(dir);  // content/demo, content/captures, assets
  std::string out;
  ASSERT_EQ(test::run_command("cd " + dir.string() + " && MRFS_VALIDATION=1 " +
                                  std::string(MRFS_EDITOR_BINARY) + " --script " +
                                  (test::source_dir() / "content/editor/build_demo.txt").string() +
                                  " --headless --size 64x38",
                              out),
            0)
      << out;
  const fs::path made = dir / "out/editor";
  Document doc;
  ASSERT_TRUE(doc.open(made / "desk.mrscene"));
  for (const char* name : {"rig left", "rig right", "real world", "textured cube (0.35 m)",
                           "grey box (1.2 m)", "golden sphere (4.5 m)", "phantom: hand (0.28 m)",
                           "display"})
    EXPECT_FALSE(doc.find(name).is_null()) << name;
  EXPECT_TRUE(doc.scene().registry.has<scene::PhantomOccluder>(doc.find("phantom: hand (0.28 m)")));
  auto near = image::read_png(made / "near.png", image::PngEncoding::srgb);
  auto far = image::read_png(made / "far.png", image::PngEncoding::srgb);
  ASSERT_TRUE(near && far);
  EXPECT_GT(mean_abs_difference(near.value(), far.value()), 1e-3);  // focus cues
  EXPECT_TRUE(fs::exists(made / "headset.png"));
  EXPECT_TRUE(fs::exists(made / "bundle/manifest.json"));
  EXPECT_TRUE(pipeline::verify_bundle(made / "headset/current"));
}

}  // namespace
}  // namespace mrfs::editor
