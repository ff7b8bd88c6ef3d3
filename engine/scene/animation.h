// Posing a scene at a time: entities with an Animation move from their rest Transform (the one
// the scene file holds). The synthetic capture films a scene frame by frame with this.
#pragma once

#include <utility>
#include <vector>

#include "engine/scene/scene.h"

namespace mrfs::scene {

// The rest poses of every animated entity, taken once before posing.
struct RestPoses {
  std::vector<std::pair<core::Entity, Transform>> poses;
};
RestPoses rest_poses(Scene& scene);

// The Transform of an animated entity at t_s, from its rest pose.
Transform animated_transform(const Transform& rest, const Animation& animation, double t_s);

// Sets every animated entity's Transform to its pose at t_s.
void pose_scene(Scene& scene, const RestPoses& rest, double t_s);

}  // namespace mrfs::scene
