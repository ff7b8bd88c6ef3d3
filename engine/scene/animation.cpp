#include "engine/scene/animation.h"

#include <cmath>

#include <glm/gtc/quaternion.hpp>

namespace mrfs::scene {

RestPoses rest_poses(Scene& scene) {
  RestPoses rest;
  scene.registry.view<Animation, Transform>().each(
      [&](core::Entity e, Animation&, Transform& t) { rest.poses.emplace_back(e, t); });
  return rest;
}

Transform animated_transform(const Transform& rest, const Animation& a, double t_s) {
  Transform t = rest;
  const double phase = 2.0 * M_PI * t_s / double(a.period_s) + double(a.phase_rad);
  t.translation += a.amplitude_m * float(std::sin(phase));
  const float length = glm::length(a.spin_axis);
  if (a.spin_deg_s != 0.0f && length > 0.0f) {
    const float angle = float(glm::radians(double(a.spin_deg_s) * t_s));
    t.rotation = glm::angleAxis(angle, a.spin_axis / length) * rest.rotation;
  }
  return t;
}

void pose_scene(Scene& scene, const RestPoses& rest, double t_s) {
  for (const auto& [entity, pose] : rest.poses) {
    if (!scene.registry.alive(entity)) continue;
    const Animation* a = scene.registry.try_get<Animation>(entity);
    Transform* t = scene.registry.try_get<Transform>(entity);
    if (a && t) *t = animated_transform(pose, *a, t_s);
  }
}

}  // namespace mrfs::scene
