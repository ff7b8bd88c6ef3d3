#include "tests/render/raster_reference.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mrfs::test {

ReferenceRaster reference_raster(const std::vector<WorldTriangle>& triangles,
                                 const render::ViewCamera& camera) {
  const int w = camera.width_px, h = camera.height_px;
  ReferenceRaster out{image::Image(w, h, 1, 0.0f),
                      image::Image(w, h, 1, std::numeric_limits<float>::infinity()),
                      image::Image(w, h, 1, 0.0f)};
  const glm::mat4 view_projection = camera.projection * camera.view;
  for (const WorldTriangle& t : triangles) {
    glm::vec2 p[3];
    float inv_w[3];
    for (int i = 0; i < 3; ++i) {
      const glm::vec4 clip = view_projection * glm::vec4(t.v[i], 1.0f);
      inv_w[i] = 1.0f / clip.w;
      // Viewport transform: NDC -1..1 to framebuffer 0..size (y already points down).
      p[i] = {(clip.x * inv_w[i] * 0.5f + 0.5f) * float(w),
              (clip.y * inv_w[i] * 0.5f + 0.5f) * float(h)};
    }
    // Vulkan: a = -1/2 sum(x_i y_{i+1} - x_{i+1} y_i); a > 0 is counter-clockwise (front).
    float area = 0;
    for (int i = 0; i < 3; ++i) area += p[i].x * p[(i + 1) % 3].y - p[(i + 1) % 3].x * p[i].y;
    area *= -0.5f;
    if (area == 0 || (area < 0 && !t.double_sided)) continue;
    const int x0 = std::max(0, int(std::floor(std::min({p[0].x, p[1].x, p[2].x}))));
    const int x1 = std::min(w - 1, int(std::ceil(std::max({p[0].x, p[1].x, p[2].x}))));
    const int y0 = std::max(0, int(std::floor(std::min({p[0].y, p[1].y, p[2].y}))));
    const int y1 = std::min(h - 1, int(std::ceil(std::max({p[0].y, p[1].y, p[2].y}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const glm::vec2 c(float(x) + 0.5f, float(y) + 0.5f);
        float b[3];
        bool inside = true;
        for (int i = 0; i < 3; ++i) {
          const glm::vec2 a = p[(i + 1) % 3], e = p[(i + 2) % 3];
          // Barycentric weight of vertex i: the sub-triangle opposite it, same orientation.
          b[i] = -0.5f *
                 ((a.x * e.y - e.x * a.y) + (e.x * c.y - c.x * e.y) + (c.x * a.y - a.x * c.y)) /
                 area;
          inside = inside && b[i] >= 0;
        }
        if (!inside) continue;
        // 1/w is linear in screen space; the view depth is w.
        const float depth = 1.0f / (b[0] * inv_w[0] + b[1] * inv_w[1] + b[2] * inv_w[2]);
        if (depth < out.depth.at(x, y, 0)) {
          out.depth.at(x, y, 0) = depth;
          out.coverage.at(x, y, 0) = 1.0f;
          out.owner.at(x, y, 0) = t.owner;
        }
      }
  }
  return out;
}

}  // namespace mrfs::test
