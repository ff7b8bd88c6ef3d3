#include "editor/preview/preview.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <glm/gtc/constants.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "engine/image/png_io.h"
#include "engine/render/view.h"
#include "engine/scene/scene_file.h"
#include "runtime/display/decomposer.h"
#include "runtime/display/gaze.h"
#include "runtime/pipeline/capture_sweep.h"
#include "runtime/pipeline/mixing.h"
#include "runtime/pipeline/mr_stack.h"

namespace mrfs::editor {
namespace fs = std::filesystem;
using core::make_error;

core::Result<std::unique_ptr<Preview>> Preview::create(gpu::Context& ctx,
                                                       PreviewSettings settings) {
  if (settings.width_px < 8 || settings.height_px < 8)
    return make_error("preview size " + std::to_string(settings.width_px) + "x" +
                      std::to_string(settings.height_px) + " is below 8x8");
  auto renderers = pipeline::make_renderers(ctx);
  if (!renderers) return renderers.error();
  return std::unique_ptr<Preview>(new Preview(ctx, settings, std::move(renderers.value())));
}

core::Status Preview::open_capture(Document& doc) {
  scene::Scene& sc = doc.scene();
  std::string path;
  sc.registry.view<scene::CaptureBackground>().each(
      [&](core::Entity, scene::CaptureBackground& bg) {
        if (path.empty()) path = sc.resolve(bg.capture).lexically_normal().string();
      });
  if (path.empty()) {
    capture_.reset();
    capture_path_.clear();
    return core::ok_status();
  }
  if (path == capture_path_ && capture_) return core::ok_status();
  auto c = rig::load_capture(path);
  if (!c) return make_error("CaptureBackground.capture: " + c.error().message);
  capture_ = std::move(c.value());
  capture_path_ = path;
  sweep_.reset();
  background_key_.clear();
  frame_ = std::min<int>(frame_, int(capture_->frames.size()) - 1);
  return core::ok_status();
}

core::Status Preview::seek(Document& doc, int frame) {
  if (auto s = open_capture(doc); !s) return s;
  if (!capture_) return make_error("the scene has no CaptureBackground to play");
  const int n = int(capture_->frames.size());
  frame_ = ((frame % n) + n) % n;  // playing loops
  return core::ok_status();
}

core::Status Preview::play(Document& doc, int frames) { return seek(doc, frame_ + frames); }

// The captured sweep holding the current frame at the preview size, kept while the frame and
// the size stay (the focus slider moves often; the sweep is read and compensated once).
core::Result<const pipeline::CaptureSweep*> Preview::sweep(int width, int height) {
  const std::string key = std::to_string(frame_) + " " + std::to_string(width) + "x" +
                          std::to_string(height) + (settings_.motion_compensation ? " mc" : "");
  if (!sweep_ || sweep_key_ != key) {
    auto s = pipeline::capture_sweep(
        ctx_, *capture_, size_t(frame_),
        settings_.motion_compensation ? motion::FlowMethod::patchmatch : motion::FlowMethod::none,
        width, height, "preview");
    if (!s) return make_error(capture_path_ + ": " + s.error().message);
    sweep_ = std::move(s.value());
    sweep_key_ = key;
  }
  return &*sweep_;
}

// The shown capture frame, decoded and cover-fitted to the view once per frame and size.
core::Result<const image::Image*> Preview::fitted_background(int width, int height) {
  const std::string key = std::to_string(frame_) + " " + std::to_string(width) + "x" + std::to_string(height);
  if (background_key_ != key) {
    auto frame = rig::read_capture_frame(*capture_, size_t(frame_));
    if (!frame) return frame.error();
    background_ = image::resize_cover_rgb(frame.value(), width, height);
    background_key_ = key;
  }
  return &background_;
}

core::Result<image::Image> Preview::render_eye(Document& doc, scene::Eye eye) {
  scene::Scene& sc = doc.scene();
  const core::Entity cam = render::find_camera(sc, eye);
  if (cam.is_null())
    return make_error(std::string("the scene has no ") + scene::eye_name(eye) + " RigCamera");
  auto view = render::camera_view(sc, cam, settings_.width_px, settings_.height_px);
  if (!view) return view.error();
  const int w = view.value().width_px, h = view.value().height_px;
  if (!focus_D_) {  // the all-in-focus composite over the capture frame
    auto raster = renderers_.raster->rasterize(sc, assets_, view.value());
    if (!raster) return raster.error();
    // Only the colour comes back from the GPU; the background was fitted to the view once per
    // frame shown, and "over" is a multiply-add a pixel (the transfers cost more than it).
    auto color = renderers_.raster->raster_color(w, h);
    if (!color) return color.error();
    const image::Image& c = color.value();
    if (!capture_) return image::to_rgb(c);
    auto background = fitted_background(w, h);
    if (!background) return background.error();
    const image::Image& bg = *background.value();
    image::Image out(w, h, 3);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int k = 0; k < 3; ++k)
          out.at(x, y, k) = c.at(x, y, k) + (1.0f - c.at(x, y, 3)) * bg.at(x, y, k);
    return out;
  }
  if (!capture_) return make_error("the focus preview mixes with the capture: the scene has none");
  auto s = sweep(w, h);
  if (!s) return s.error();
  const double focus[] = {*focus_D_};
  auto mixed = pipeline::mix_mr_stack(renderers_.passes(), sc, assets_, eye, s.value()->stack,
                                      focus, w, h,
                                      s.value()->depth_m.empty() ? nullptr : &s.value()->depth_m);
  if (!mixed) return mixed.error();
  return image::to_rgb(mixed.value().stack.images.at(0));
}

core::Result<image::Image> Preview::render_headset(Document& doc) {
  if (!capture_) return make_error("the headset view shows the capture: the scene has none");
  // The pipeline owns a scene: the document's, as it is now.
  auto copy = scene::scene_from_json(doc.text(), "the edited scene", doc.scene().folder);
  if (!copy) return copy.error();
  auto layout = pipeline::scene_display_layout(copy.value());
  if (!layout) return layout.error();
  if (!layout.value()) return make_error("the headset view needs a DisplayLayout in the scene");
  if (!headset_ || !headset_->set_scene(std::move(copy.value()))) {
    auto again = scene::scene_from_json(doc.text(), "the edited scene", doc.scene().folder);
    if (!again) return again.error();
    pipeline::FramePipelineSettings fs;
    fs.width_px = settings_.width_px;
    fs.height_px = settings_.height_px;
    fs.motion = motion::FlowMethod::none;  // the sweep is compensated (or not) already
    auto p = pipeline::FramePipeline::create(ctx_, std::move(again.value()), fs);
    if (!p) return p.error();
    headset_ = std::move(p.value());
  }
  // The user looks at `looked_at`; the tracker reports it off by the error.
  const double looked_at = focus_D_.value_or(headset_->layout().center_D);
  headset_->set_tracker(std::make_unique<display::FixedGaze>(
      std::max(0.0, looked_at + settings_.tracker_error_D)));
  auto s = sweep(settings_.width_px, settings_.height_px);
  if (!s) return s.error();
  auto frame = headset_->process_compensated(scene::Eye::left, s.value()->stack,
                                             s.value()->depth_m, 0);
  if (!frame) return frame.error();
  std::vector<image::Image> tiles;
  for (const auto& p : frame.value().panels.images) tiles.push_back(image::to_rgb(p));
  tiles.push_back(image::to_rgb(
      display::perceive(frame.value().panels, frame.value().display.layout, looked_at)));
  return image::tile(tiles, int(tiles.size()), 4, 0.0f);
}

core::Result<image::Image> Preview::render_real_depth(Document& doc) {
  if (!capture_) return make_error("the real depth overlay is over the capture: the scene has none");
  scene::Scene& sc = doc.scene();
  const core::Entity cam = render::find_camera(sc, scene::Eye::left);
  if (cam.is_null()) return make_error("the scene has no left RigCamera");
  auto view = render::camera_view(sc, cam, settings_.width_px, settings_.height_px);
  if (!view) return view.error();
  const int w = view.value().width_px, h = view.value().height_px;
  auto s = sweep(w, h);
  if (!s) return s.error();
  scene::RealDepth settings;  // the scene's, else the defaults
  sc.registry.view<scene::RealDepth>().each([&](core::Entity, scene::RealDepth& r) { settings = r; });
  auto real = pipeline::real_depth_map(renderers_.passes(), sc, assets_, scene::Eye::left, settings,
                                       s.value()->stack,
                                       s.value()->depth_m.empty() ? nullptr : &s.value()->depth_m,
                                       w, h);
  if (!real) return real.error();
  // Half the capture frame, half the depth in colour: near red through yellow to far blue;
  // where nothing real is known the frame shows alone.
  // The image of the sweep at the shown frame's focus: the user picks the frame that shows the
  // real object sharp.
  const image::FocalStack& sweep_stack = s.value()->stack;
  const double shown_D = capture_->frames[size_t(frame_)].focus_D;
  size_t k = 0;
  for (size_t i = 1; i < sweep_stack.size(); ++i)
    if (std::abs(sweep_stack.focus_D[i] - shown_D) < std::abs(sweep_stack.focus_D[k] - shown_D)) k = i;
  const image::Image& frame = sweep_stack.images[k];
  const image::Image& depth = real.value().depth_D;
  image::Image out(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float D = depth.at(x, y, 0), t = std::clamp(D / 5.0f, 0.0f, 1.0f);
      const float ramp[3] = {t, std::clamp(1.5f * (1.0f - std::abs(t - 0.5f) * 2.0f), 0.0f, 1.0f),
                             1.0f - t};
      for (int c = 0; c < 3; ++c)
        out.at(x, y, c) = D > 0 ? 0.5f * frame.at(x, y, c) + 0.5f * ramp[c] : frame.at(x, y, c);
    }
  return out;
}

namespace {
void draw_line_px(image::Image& img, glm::vec2 qa, glm::vec2 qb, glm::vec3 colour);

// Draws the segment a-b (world space) into the image through the camera; segments reaching
// behind the camera are not drawn.
void draw_line(image::Image& img, const render::ViewCamera& cam, glm::vec3 a, glm::vec3 b,
               glm::vec3 colour) {
  const glm::mat4 m = cam.projection * cam.view;
  const glm::vec4 pa = m * glm::vec4(a, 1.0f), pb = m * glm::vec4(b, 1.0f);
  if (pa.w < cam.near_m || pb.w < cam.near_m) return;
  auto pixel = [&](const glm::vec4& p) {
    return glm::vec2((p.x / p.w * 0.5f + 0.5f) * img.width, (p.y / p.w * 0.5f + 0.5f) * img.height);
  };
  draw_line_px(img, pixel(pa), pixel(pb), colour);
}

void draw_line_px(image::Image& img, glm::vec2 qa, glm::vec2 qb, glm::vec3 colour) {
  const int steps = int(std::ceil(std::max(std::abs(qb.x - qa.x), std::abs(qb.y - qa.y)))) + 1;
  if (steps > 100000) return;
  for (int i = 0; i <= steps; ++i) {
    const glm::vec2 q = qa + (qb - qa) * (float(i) / float(steps));
    const int x = int(q.x), y = int(q.y);
    if (x < 0 || y < 0 || x >= img.width || y >= img.height) continue;
    for (int c = 0; c < 3; ++c) img.at(x, y, c) = colour[c];
  }
}

// The four corners of a camera's view at `depth_m`, in world space.
std::array<glm::vec3, 4> view_corners(scene::Scene& sc, core::Entity cam, float depth_m) {
  const auto& rig = sc.registry.get<scene::RigCamera>(cam);
  const glm::mat4 world = scene::world_matrix(sc.registry, cam);
  const float ty = std::tan(glm::radians(rig.fov_y_deg) * 0.5f);
  const float tx = ty * float(rig.width_px) / float(std::max(1, rig.height_px));
  std::array<glm::vec3, 4> out;
  const float sx[4] = {-1, 1, 1, -1}, sy[4] = {-1, -1, 1, 1};
  for (int i = 0; i < 4; ++i)
    out[size_t(i)] = glm::vec3(world * glm::vec4(sx[i] * tx * depth_m, sy[i] * ty * depth_m, -depth_m, 1.0f));
  return out;
}

// x red, y green, z blue, three pixels thick to be easy to grab: segments (translate), segments
// ending in a square (scale) or rings (rotate).
void draw_gizmo(image::Image& out, const Preview::Gizmo& g) {
  const glm::vec3 colours[3] = {{1, 0.2f, 0.2f}, {0.2f, 1, 0.2f}, {0.3f, 0.5f, 1}};
  for (int i = 0; i < 3; ++i) {
    const glm::vec2 tip = g.tip_px[size_t(i)];
    std::vector<std::pair<glm::vec2, glm::vec2>> segments;
    if (g.mode == GizmoMode::rotate) {
      const auto& ring = g.ring_px[size_t(i)];
      for (size_t k = 0; k + 1 < ring.size(); ++k) segments.push_back({ring[k], ring[k + 1]});
    } else {
      segments.push_back({g.origin_px, tip});
    }
    if (g.mode == GizmoMode::scale) {
      const glm::vec2 c[4] = {tip + glm::vec2(-3, -3), tip + glm::vec2(3, -3), tip + glm::vec2(3, 3),
                              tip + glm::vec2(-3, 3)};
      for (int k = 0; k < 4; ++k) segments.push_back({c[k], c[(k + 1) % 4]});
    }
    for (const auto& [a, b] : segments)
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          draw_line_px(out, a + glm::vec2(dx, dy), b + glm::vec2(dx, dy), colours[i]);
  }
}
}  // namespace

void Preview::frame_entity(Document& doc, core::Entity e) {
  if (e.is_null() || !doc.scene().registry.alive(e)) return;
  orbit_.target = glm::vec3(scene::world_matrix(doc.scene().registry, e)[3]);
}

render::ViewCamera Preview::free_camera() const {
  render::ViewCamera cam;
  cam.width_px = settings_.width_px;
  cam.height_px = settings_.height_px;
  cam.near_m = 0.02f;
  cam.far_m = 200.0f;
  const float yaw = glm::radians(orbit_.yaw_deg), pitch = glm::radians(orbit_.pitch_deg);
  const glm::vec3 eye = orbit_.target + orbit_.distance_m * glm::vec3(std::cos(pitch) * std::sin(yaw),
                                                                      std::sin(pitch),
                                                                      std::cos(pitch) * std::cos(yaw));
  cam.view = glm::lookAt(eye, orbit_.target, glm::vec3(0, 1, 0));
  cam.projection = glm::perspectiveRH_ZO(glm::radians(orbit_.fov_y_deg),
                                         float(cam.width_px) / float(cam.height_px), cam.near_m,
                                         cam.far_m);
  cam.projection[1][1] *= -1.0f;
  return cam;
}

namespace {
std::optional<glm::vec2> project_px(const render::ViewCamera& cam, glm::vec3 p) {
  const glm::vec4 c = cam.projection * cam.view * glm::vec4(p, 1.0f);
  if (c.w < cam.near_m) return std::nullopt;
  return glm::vec2((c.x / c.w * 0.5f + 0.5f) * cam.width_px, (c.y / c.w * 0.5f + 0.5f) * cam.height_px);
}
}  // namespace

namespace {
glm::mat4 parent_frame(scene::Scene& sc, core::Entity e) {
  const core::Entity parent = sc.registry.get<scene::Transform>(e).parent;
  return sc.registry.alive(parent) ? scene::world_matrix(sc.registry, parent) : glm::mat4(1.0f);
}
}  // namespace

std::optional<Preview::Gizmo> Preview::gizmo(Document& doc) {
  scene::Scene& sc = doc.scene();
  const core::Entity e = doc.selected();
  if (view_ != ViewMode::free || e.is_null() || !sc.registry.alive(e) ||
      !sc.registry.has<scene::Transform>(e))
    return std::nullopt;
  return gizmo_at(parent_frame(sc, e), sc.registry.get<scene::Transform>(e).translation);
}

// The gizmo of an entity at local translation `local` in a parent `frame`.
std::optional<Preview::Gizmo> Preview::gizmo_at(const glm::mat4& frame, glm::vec3 local) const {
  const render::ViewCamera cam = free_camera();
  const glm::vec3 at(frame * glm::vec4(local, 1.0f));
  const float length_m = 0.15f * orbit_.distance_m;  // the same size on screen at any distance
  auto origin = project_px(cam, at);
  if (!origin) return std::nullopt;
  Gizmo g;
  g.mode = gizmo_mode_;
  g.origin_px = *origin;
  std::array<glm::vec3, 3> unit;
  for (int i = 0; i < 3; ++i) {
    const glm::vec3 axis(frame[i]);
    const float scale = std::max(glm::length(axis), 1e-6f);
    unit[size_t(i)] = axis / scale;
    auto tip = project_px(cam, at + unit[size_t(i)] * length_m);
    if (!tip) return std::nullopt;
    g.tip_px[size_t(i)] = *tip;
    g.axis_local[size_t(i)] = glm::vec3(0.0f);
    g.axis_local[size_t(i)][i] = length_m / scale;  // the handle's length in local units
  }
  // The ring about axis i runs from axis i+1 towards axis i+2: the way a positive
  // (right-handed) rotation about axis i turns.
  constexpr int ring_points = 48;
  for (int i = 0; i < 3; ++i) {
    const glm::vec3 u = unit[size_t((i + 1) % 3)], v = unit[size_t((i + 2) % 3)];
    std::vector<glm::vec2> ring;
    for (int k = 0; k <= ring_points; ++k) {
      const float t = 2.0f * glm::pi<float>() * float(k) / ring_points;
      auto p = project_px(cam, at + length_m * (std::cos(t) * u + std::sin(t) * v));
      if (!p) {
        ring.clear();
        break;
      }
      ring.push_back(*p);
    }
    g.ring_px[size_t(i)] = std::move(ring);
  }
  return g;
}

namespace {
// The distance from p to the segment a-b, and where along it (0 at a, 1 at b).
std::pair<float, float> segment_distance(glm::vec2 p, glm::vec2 a, glm::vec2 b) {
  const float len2 = glm::dot(b - a, b - a);
  const float t = len2 > 0 ? std::clamp(glm::dot(p - a, b - a) / len2, 0.0f, 1.0f) : 0.0f;
  return {glm::length(p - (a + t * (b - a))), t};
}

// The segment of a ring nearest to p: its index and distance.
std::pair<int, float> nearest_ring_segment(const std::vector<glm::vec2>& ring, glm::vec2 p) {
  int best = -1;
  float best_d = std::numeric_limits<float>::infinity();
  for (size_t k = 0; k + 1 < ring.size(); ++k) {
    const float d = segment_distance(p, ring[k], ring[k + 1]).first;
    if (d < best_d) {
      best_d = d;
      best = int(k);
    }
  }
  return {best, best_d};
}
}  // namespace

int Preview::gizmo_handle_at(Document& doc, glm::vec2 p, float reach_px) {
  const auto g = gizmo(doc);
  if (!g) return -1;
  int best = -1;
  float best_d = reach_px;
  for (int i = 0; i < 3; ++i) {
    float d = std::numeric_limits<float>::infinity();
    if (g->mode == GizmoMode::rotate) {
      d = nearest_ring_segment(g->ring_px[size_t(i)], p).second;
    } else {
      const auto [distance, t] = segment_distance(p, g->origin_px, g->tip_px[size_t(i)]);
      if (t > 0.15f) d = distance;  // not at the shared origin, where all three meet
    }
    if (d <= best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

std::optional<Preview::GizmoDrag> Preview::begin_gizmo_drag(Document& doc, glm::vec2 point_px,
                                                           float reach_px) {
  const int axis = gizmo_handle_at(doc, point_px, reach_px);
  if (axis < 0) return std::nullopt;
  return GizmoDrag{axis, point_px, doc.scene().registry.get<scene::Transform>(doc.selected())};
}

core::Status Preview::drag_gizmo(Document& doc, const GizmoDrag& drag, glm::vec2 pixels,
                                 float snap, const std::string& merge_key) {
  const int axis = drag.axis;
  if (axis < 0 || axis > 2) return make_error("gizmo axis " + std::to_string(axis) + " is not x, y or z");
  if (!gizmo(doc)) return make_error("no gizmo: select an entity with a Transform in the free view");
  // The handles as they were where the drag began: the drag is measured against them.
  const auto g = gizmo_at(parent_frame(doc.scene(), doc.selected()), drag.from.translation);
  if (!g) return make_error("the drag began behind the camera");
  const core::Entity e = doc.selected();
  if (gizmo_mode_ == GizmoMode::rotate) {
    const auto& ring = g->ring_px[size_t(axis)];
    const int k = nearest_ring_segment(ring, drag.grab_px).first;
    if (k < 0) return make_error("that ring reaches behind the camera: orbit to drag it");
    const glm::vec2 step = ring[size_t(k) + 1] - ring[size_t(k)];
    const float step_px = glm::length(step);
    const float per_radian_px = step_px * float(ring.size() - 1) / (2.0f * glm::pi<float>());
    if (per_radian_px < 2.0f) return make_error("that ring is edge-on: orbit to drag it");
    float degrees = glm::degrees(glm::dot(pixels, step / step_px) / per_radian_px);
    if (snap > 0) degrees = std::round(degrees / snap) * snap;
    glm::vec3 about(0.0f);
    about[axis] = 1.0f;
    const glm::quat turned = glm::normalize(glm::angleAxis(glm::radians(degrees), about) * drag.from.rotation);
    return doc.set_field(e, "Transform", "rotation", turned, merge_key);
  }
  const glm::vec2 handle = g->tip_px[size_t(axis)] - g->origin_px;
  const float handle_px = glm::length(handle);
  if (handle_px < 1.0f) return make_error("that axis points at the camera: orbit to drag it");
  const float share = glm::dot(pixels, handle / handle_px) / handle_px;
  if (gizmo_mode_ == GizmoMode::scale) {
    glm::vec3 scale = drag.from.scale;
    float s = std::max(scale[axis] * (1.0f + share), 1e-3f);
    if (snap > 0) s = std::max(std::round(s / snap) * snap, snap);
    scale[axis] = s;
    return doc.set_field(e, "Transform", "scale", scale, merge_key);
  }
  glm::vec3 moved = drag.from.translation + share * g->axis_local[size_t(axis)];
  if (snap > 0) moved[axis] = std::round(moved[axis] / snap) * snap;
  return doc.set_field(e, "Transform", "translation", moved, merge_key);
}

core::Result<render::ViewCamera> Preview::pick_camera(Document& doc) {
  if (view_ == ViewMode::free) return free_camera();
  if (view_ == ViewMode::headset) return make_error("the headset view has nothing to pick");
  const scene::Eye eye = view_ == ViewMode::right ? scene::Eye::right : scene::Eye::left;
  const core::Entity cam = render::find_camera(doc.scene(), eye);
  if (cam.is_null())
    return make_error(std::string("the scene has no ") + scene::eye_name(eye) + " RigCamera");
  return render::camera_view(doc.scene(), cam, settings_.width_px, settings_.height_px);
}

core::Result<core::Entity> Preview::pick(Document& doc, glm::vec2 point_px) {
  auto cam = pick_camera(doc);
  if (!cam) return cam.error();
  // One raster pass with ids: only on a click, so the views themselves do not pay for it.
  auto raster = renderers_.raster->rasterize(doc.scene(), assets_, cam.value());
  if (!raster) return raster.error();
  auto ids = renderers_.raster->entity_ids(cam.value().width_px, cam.value().height_px);
  if (!ids) return ids.error();
  return ids.value().at(int(std::floor(point_px.x)), int(std::floor(point_px.y)));
}

core::Result<image::Image> Preview::render_free(Document& doc) {
  scene::Scene& sc = doc.scene();
  const int w = settings_.width_px, h = settings_.height_px;
  const render::ViewCamera cam = free_camera();
  auto rendered = renderers_.raster->render(sc, assets_, cam, nullptr);
  if (!rendered) return rendered.error();
  const image::Image& color = rendered.value().color;  // premultiplied RGBA
  image::Image out(w, h, 3);
  const float background[3] = {0.05f, 0.05f, 0.06f};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c)
        out.at(x, y, c) = color.at(x, y, c) + (1.0f - color.at(x, y, 3)) * background[c];
  // The rig cameras' frusta (to 0.3 m) and the display volume in the left camera's view.
  for (scene::Eye e : {scene::Eye::left, scene::Eye::right}) {
    const core::Entity rig = render::find_camera(sc, e);
    if (rig.is_null()) continue;
    const glm::vec3 colour = e == scene::Eye::left ? glm::vec3(0, 1, 1) : glm::vec3(1, 0, 1);
    const glm::vec3 origin(scene::world_matrix(sc.registry, rig)[3]);
    const auto far = view_corners(sc, rig, 0.3f);
    for (int i = 0; i < 4; ++i) {
      draw_line(out, cam, origin, far[size_t(i)], colour);
      draw_line(out, cam, far[size_t(i)], far[size_t((i + 1) % 4)], colour);
    }
  }
  auto layout = pipeline::scene_display_layout(sc);
  const core::Entity left = render::find_camera(sc, scene::Eye::left);
  if (layout && layout.value() && !left.is_null()) {
    const display::Layout& l = *layout.value();
    const double near_D = l.center_D + 0.5 * l.volume_D, far_D = l.center_D - 0.5 * l.volume_D;
    const auto a = view_corners(sc, left, float(1.0 / near_D));
    const auto b = view_corners(sc, left, float(far_D > 0.02 ? 1.0 / far_D : 50.0));
    const glm::vec3 yellow(1.0f, 0.85f, 0.1f);
    for (int i = 0; i < 4; ++i) {
      draw_line(out, cam, a[size_t(i)], a[size_t((i + 1) % 4)], yellow);
      draw_line(out, cam, b[size_t(i)], b[size_t((i + 1) % 4)], yellow);
      draw_line(out, cam, a[size_t(i)], b[size_t(i)], yellow);
    }
  }
  if (const auto g = gizmo(doc)) draw_gizmo(out, *g);
  return out;
}

std::string Preview::state_key() const {
  std::string key = std::to_string(frame_) + "|" + (focus_D_ ? std::to_string(*focus_D_) : "-") +
                    "|" + std::to_string(int(view_)) + "|" + std::to_string(int(gizmo_mode_)) + "|" +
                    std::to_string(settings_.tracker_error_D) +
                    (settings_.motion_compensation ? "|mc|" : "|-|");
  for (float v : {orbit_.yaw_deg, orbit_.pitch_deg, orbit_.distance_m, orbit_.fov_y_deg,
                  orbit_.target.x, orbit_.target.y, orbit_.target.z})
    key += std::to_string(v) + ",";
  return key;
}

core::Result<image::Image> Preview::render(Document& doc) {
  if (auto s = open_capture(doc); !s) return s.error();
  switch (view_) {
    case ViewMode::left:
      return render_eye(doc, scene::Eye::left);
    case ViewMode::right:
      return render_eye(doc, scene::Eye::right);
    case ViewMode::headset:
      return render_headset(doc);
    case ViewMode::real_depth:
      return render_real_depth(doc);
    case ViewMode::free:
      return render_free(doc);
  }
  return make_error("unknown view");
}

// ---- script commands ----

core::Status PreviewCommands::focus(double diopters) {
  preview_.set_focus(diopters);
  return core::ok_status();
}

core::Status PreviewCommands::view(const std::string& which) {
  if (which == "left") preview_.set_view(ViewMode::left);
  else if (which == "right") preview_.set_view(ViewMode::right);
  else if (which == "headset") preview_.set_view(ViewMode::headset);
  else if (which == "depth") preview_.set_view(ViewMode::real_depth);
  else if (which == "free") preview_.set_view(ViewMode::free);
  else return make_error("'" + which + "' is not left, right, headset, depth or free");
  return core::ok_status();
}

core::Status PreviewCommands::screenshot(const fs::path& png) {
  auto image = preview_.render(doc_);
  if (!image) return image.error();
  std::error_code ec;
  if (png.has_parent_path()) fs::create_directories(png.parent_path(), ec);
  return image::write_png(png, image.value(), image::PngEncoding::srgb);
}

}  // namespace mrfs::editor
