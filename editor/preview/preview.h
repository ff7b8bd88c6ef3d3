// What the editor's viewport shows, rendered offscreen (no window, so scripts and tests see
// exactly what the UI shows): the scene through the left or right rig camera over the current
// frame of the recorded capture its CaptureBackground names; with a focus distance, the MR
// focal stack's image at that focus (rendered as a focal stack and mixed with the captured
// sweep at that frame); and the headset view: the layered display's panels for the eye and the
// image perceived when focused at a chosen distance, the volume placed by a tracker that errs
// by a chosen amount.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "editor/document/document.h"
#include "editor/document/script.h"

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "engine/gpu/context.h"
#include "engine/image/image.h"
#include "engine/render/view.h"
#include "runtime/pipeline/capture_sweep.h"
#include "runtime/pipeline/frame_pipeline.h"
#include "runtime/rig/capture_folder.h"

namespace mrfs::editor {

// left/right: through that rig camera; headset: the display's panels and the perceived image;
// real_depth: the left camera's view with the real depth map the mixing uses (phantom
// geometry, the capture's depth or depth from focus, as the scene's RealDepth says) laid over
// the capture frame, to check that phantoms fit the real objects they stand for.
// free: an orbit camera around a target, over a plain background, with the rig cameras'
// frusta (left cyan, right magenta) and the display volume (yellow, in the left camera's view).
enum class ViewMode { left, right, headset, real_depth, free };

enum class GizmoMode { translate, rotate, scale };

struct OrbitCamera {
  glm::vec3 target{0.0f, 0.0f, -1.0f};
  float yaw_deg = 35.0f;    // about +Y, from looking down -Z
  float pitch_deg = 20.0f;  // above the target's horizon
  float distance_m = 2.5f;
  float fov_y_deg = 45.0f;
};

struct PreviewSettings {
  int width_px = 256;  // the preview size (the paper's 1024x602 is for mrfs eval and run)
  int height_px = 150;
  bool motion_compensation = false;  // of the captured sweep (PatchMatch) when it is shown
  double tracker_error_D = 0.0;       // headset view: the volume is placed at vergence + this
};

class Preview {
 public:
  static core::Result<std::unique_ptr<Preview>> create(gpu::Context& ctx, PreviewSettings settings);

  // The capture frame shown (of the scene's CaptureBackground); seeking past the end wraps.
  core::Status seek(Document& doc, int frame);
  // Advances `frames` frames, as playing does between two looks.
  core::Status play(Document& doc, int frames);
  int frame() const { return frame_; }
  // The recording shown (nothing if the scene has no CaptureBackground), as of the last
  // seek() or render().
  const rig::Capture* capture() const { return capture_ ? &*capture_ : nullptr; }
  std::optional<double> focus() const { return focus_D_; }
  // A focus distance for the left/right views (nothing: the all-in-focus composite) and the
  // eye's focus in the headset view (nothing: where the user looks, the display's centre).
  void set_focus(std::optional<double> diopters) { focus_D_ = diopters; }
  void set_view(ViewMode view) { view_ = view; }
  ViewMode view() const { return view_; }
  PreviewSettings& settings() { return settings_; }
  OrbitCamera& orbit() { return orbit_; }
  // The free view looks at the entity's world position ("F": frame the selection).
  void frame_entity(Document& doc, core::Entity e);

  // The gizmo of the free view on the selection, along its parent's axes (x red, y green,
  // z blue), in preview pixels: translate and scale handles are the segments origin_px ->
  // tip_px; rotate handles are the rings about each axis (ring_px, closed, in the direction a
  // positive rotation turns). Nothing without a selection with a Transform, outside the free
  // view, or when the entity is behind the camera.
  struct Gizmo {
    GizmoMode mode = GizmoMode::translate;
    glm::vec2 origin_px{0.0f};
    std::array<glm::vec2, 3> tip_px{};
    std::array<std::vector<glm::vec2>, 3> ring_px;  // empty where the ring reaches behind the camera
    std::array<glm::vec3, 3> axis_local{};  // one handle's length in the local translation
  };
  std::optional<Gizmo> gizmo(Document& doc);
  void set_gizmo_mode(GizmoMode mode) { gizmo_mode_ = mode; }
  GizmoMode gizmo_mode() const { return gizmo_mode_; }
  // The handle under a point (preview pixels) within `reach_px`, or -1.
  int gizmo_handle_at(Document& doc, glm::vec2 point_px, float reach_px);
  // A drag of a handle: which, where it was grabbed, and the selection's transform then.
  struct GizmoDrag {
    int axis = -1;  // 0 x, 1 y, 2 z
    glm::vec2 grab_px{0.0f};
    scene::Transform from;
  };
  // The drag that a press at `point_px` begins, or nothing off the handles.
  std::optional<GizmoDrag> begin_gizmo_drag(Document& doc, glm::vec2 point_px, float reach_px);
  // The drag moved `pixels` (preview pixels, x right, y down) since it began. translate: along
  // the axis by the dragged length's share of the handle; rotate: about the axis by the
  // length dragged along the ring (one radian per radian of the ring on screen); scale: that
  // axis's scale times 1 + the share. `snap` > 0 rounds the result to its multiples: metres,
  // degrees or scale steps. One undo step per `merge_key`.
  core::Status drag_gizmo(Document& doc, const GizmoDrag& drag, glm::vec2 pixels, float snap,
                          const std::string& merge_key);

  // The entity drawn at a point of the viewport's image (preview pixels) in the left, right,
  // real depth and free views, read from the raster pass's entity ids (phantoms included);
  // null where nothing is drawn. The headset view picks nothing.
  core::Result<core::Entity> pick(Document& doc, glm::vec2 point_px);

  // Everything of the preview's own that render() shows (view, frame, focus, camera, gizmo):
  // with the document's revision and selection, it tells when to render again.
  std::string state_key() const;

  // The viewport's image now (linear RGB at the preview size; the headset view is the eye's
  // panels, near first, then the perceived image, side by side).
  core::Result<image::Image> render(Document& doc);

 private:
  Preview(gpu::Context& ctx, PreviewSettings settings, pipeline::Renderers renderers)
      : ctx_(ctx), settings_(settings), renderers_(std::move(renderers)) {}
  core::Status open_capture(Document& doc);
  core::Result<image::Image> render_eye(Document& doc, scene::Eye eye);
  core::Result<image::Image> render_headset(Document& doc);
  core::Result<image::Image> render_real_depth(Document& doc);
  core::Result<image::Image> render_free(Document& doc);
  render::ViewCamera free_camera() const;
  std::optional<Gizmo> gizmo_at(const glm::mat4& parent_frame, glm::vec3 local) const;
  core::Result<render::ViewCamera> pick_camera(Document& doc);
  core::Result<const pipeline::CaptureSweep*> sweep(int width, int height);
  core::Result<const image::Image*> fitted_background(int width, int height);

  gpu::Context& ctx_;
  PreviewSettings settings_;
  pipeline::Renderers renderers_;
  scene::AssetCache assets_;
  std::optional<rig::Capture> capture_;
  std::string capture_path_;  // the CaptureBackground it was opened from
  int frame_ = 0;
  std::optional<double> focus_D_;
  ViewMode view_ = ViewMode::left;
  OrbitCamera orbit_;
  GizmoMode gizmo_mode_ = GizmoMode::translate;
  std::unique_ptr<pipeline::FramePipeline> headset_;
  std::optional<pipeline::CaptureSweep> sweep_;  // of frame_, at sweep_key_'s size
  std::string sweep_key_;
  image::Image background_;  // a capture frame of capture_path_ fitted to a view: background_key_
  std::string background_key_;
};

// The script commands that need a viewport, on a Preview: scripts run headless with them.
class PreviewCommands : public ViewCommands {
 public:
  PreviewCommands(Document& doc, Preview& preview) : doc_(doc), preview_(preview) {}
  core::Status capture_seek(int frame) override { return preview_.seek(doc_, frame); }
  core::Status capture_play(int frames) override { return preview_.play(doc_, frames); }
  core::Status focus(double diopters) override;
  core::Status view(const std::string& which) override;
  core::Status screenshot(const std::filesystem::path& png) override;

 private:
  Document& doc_;
  Preview& preview_;
};

}  // namespace mrfs::editor
