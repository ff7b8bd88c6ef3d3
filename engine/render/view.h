// A view of the scene from a rig camera: matrices and resolution.
#pragma once

#include <glm/mat4x4.hpp>

#include "engine/core/result.h"
#include "engine/scene/scene.h"

namespace mrfs::render {

struct ViewCamera {
  glm::mat4 view{1.0f};        // world -> camera (camera looks down -Z)
  glm::mat4 projection{1.0f};  // camera -> Vulkan clip space (y down, depth 0..1)
  int width_px = 1024;
  int height_px = 602;
  float near_m = 0.05f;
  float far_m = 100.0f;
};

// The view of the entity's RigCamera, at its own resolution unless width/height are given.
core::Result<ViewCamera> camera_view(scene::Scene& scene, core::Entity camera, int width_px = 0,
                                     int height_px = 0);

// Focal length in pixels of the view's projection (pixels per unit of tan(angle)).
double focal_length_px(const ViewCamera& camera);

// The view from a point offset_m (camera space: x right, y up, metres) beside the camera's
// centre, looking the same way. With focus_D > 0 the projection is sheared so that the plane at
// 1 / focus_D metres projects exactly as in the centre view: one sample of a lens aperture
// focused there (accumulation-buffer depth of field).
ViewCamera offset_view(const ViewCamera& centre, glm::vec2 offset_m, double focus_D = 0.0);

// The RigCamera entity serving an eye, or null.
core::Entity find_camera(scene::Scene& scene, scene::Eye eye);

}  // namespace mrfs::render
