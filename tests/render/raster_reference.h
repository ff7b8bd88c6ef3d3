// Plain C++ reference of the raster pass's geometry: which pixels triangles cover and their
// linear depth and which triangle is nearest, with the GPU's conventions (pixel-centre sampling, Vulkan's counter-clockwise
// front faces with back faces culled, perspective-correct depth, nearest surface wins).
#pragma once

#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "engine/image/image.h"
#include "engine/render/view.h"

namespace mrfs::test {

struct WorldTriangle {
  glm::vec3 v[3];
  bool double_sided = false;
  float owner = 0;  // what the owner image records where this triangle is nearest
};

struct ReferenceRaster {
  image::Image coverage;  // 1 where a triangle covers the pixel centre
  image::Image depth;     // metres along the view axis, +inf where uncovered
  image::Image owner;     // the nearest triangle's owner, 0 where uncovered
};

// All vertices must lie in front of the near plane (the reference does not clip).
ReferenceRaster reference_raster(const std::vector<WorldTriangle>& triangles,
                                 const render::ViewCamera& camera);

}  // namespace mrfs::test
