#include "engine/render/view.h"

#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace mrfs::render {

core::Result<ViewCamera> camera_view(scene::Scene& scene, core::Entity camera, int width_px,
                                     int height_px) {
  const auto* rig = scene.registry.try_get<scene::RigCamera>(camera);
  if (!rig) return core::make_error("entity is not a RigCamera");
  ViewCamera v;
  v.width_px = width_px > 0 ? width_px : rig->width_px;
  v.height_px = height_px > 0 ? height_px : rig->height_px;
  v.near_m = rig->near_m;
  v.far_m = rig->far_m;
  if (!(v.far_m > v.near_m)) return core::make_error("RigCamera.far_m must exceed near_m");
  // Rigid pose only: scale in the camera's transform chain would distort depths.
  glm::mat4 world = scene::world_matrix(scene.registry, camera);
  for (int c = 0; c < 3; ++c) world[c] = glm::vec4(glm::normalize(glm::vec3(world[c])), 0.0f);
  v.view = glm::inverse(world);
  v.projection = glm::perspectiveRH_ZO(glm::radians(rig->fov_y_deg),
                                       float(v.width_px) / float(v.height_px), v.near_m, v.far_m);
  v.projection[1][1] *= -1.0f;  // Vulkan's clip space has y pointing down
  return v;
}

double focal_length_px(const ViewCamera& camera) {
  return std::abs(double(camera.projection[1][1])) * camera.height_px / 2.0;
}

ViewCamera offset_view(const ViewCamera& centre, glm::vec2 offset_m, double focus_D) {
  ViewCamera v = centre;
  v.view = glm::translate(glm::mat4(1.0f), glm::vec3(-offset_m, 0.0f)) * centre.view;
  // A point at depth z moves by -f * offset / z pixels (y flipped: image y points down);
  // shifting the image back by f * offset * focus_D pins the focus plane. Adding d to the
  // projection's z column moves x_ndc by -d, as clip w = -z_camera.
  const double f = focal_length_px(centre);
  const double shift_x_px = f * offset_m.x * focus_D;
  const double shift_y_px = -f * offset_m.y * focus_D;
  v.projection[2][0] -= float(2.0 * shift_x_px / centre.width_px);
  v.projection[2][1] -= float(2.0 * shift_y_px / centre.height_px);
  return v;
}

core::Entity find_camera(scene::Scene& scene, scene::Eye eye) {
  core::Entity found = core::null_entity;
  scene.registry.view<scene::RigCamera>().each([&](core::Entity e, scene::RigCamera& c) {
    if (c.eye == eye && found.is_null()) found = e;
  });
  return found;
}

}  // namespace mrfs::render
