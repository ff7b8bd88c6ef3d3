#include "tests/render/focal_stack_reference.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/packing.hpp>

namespace mrfs::test {
namespace {
// The GPU's MPI atlases store half floats: the reference stores what they would.
float as_half(float v) { return glm::unpackHalf1x16(glm::packHalf1x16(v)); }

int plane_of(float depth_m, const scene::FocalStackSettings& s) {
  const float step = (s.mpi_near_D - s.mpi_far_D) / float(s.mpi_planes - 1);
  const int k = int(std::floor((1.0f / depth_m - s.mpi_far_D) / step + 0.5f));
  return std::clamp(k, 0, s.mpi_planes - 1);
}

bool inside(int x, int y, const image::Image& img) {
  return x >= 0 && y >= 0 && x < img.width && y < img.height;
}

void set_rgba(image::Image& img, int x, int y, const image::Image& from, int fx, int fy) {
  for (int c = 0; c < 4; ++c) img.at(x, y, c) = from.at(fx, fy, c);
}

// Disk of `radius` pixels around (x, y): area max(1, pi r^2) made of whole rings of equal
// squared distance while they fit and the remaining fraction of the next ring; normalized by
// the area (taps outside the image count as empty).
void disk_average(const image::Image& src, int x, int y, float radius, float out[4]) {
  const float area = std::max(1.0f, 3.14159265f * radius * radius);
  const int n = int(std::ceil(radius)) + 2;
  float sum[4] = {0, 0, 0, 0};
  int covered = 0;
  for (int d2 = 0; d2 <= 2 * n * n; ++d2) {
    std::vector<std::pair<int, int>> ring;
    for (int dy = -n; dy <= n; ++dy)
      for (int dx = -n; dx <= n; ++dx)
        if (dx * dx + dy * dy == d2) ring.emplace_back(dx, dy);
    if (ring.empty()) continue;
    const float w = std::min(1.0f, (area - float(covered)) / float(ring.size()));
    for (auto [dx, dy] : ring)
      if (inside(x + dx, y + dy, src))
        for (int c = 0; c < 4; ++c) sum[c] += w * src.at(x + dx, y + dy, c);
    if (w < 1.0f) break;
    covered += int(ring.size());
  }
  for (int c = 0; c < 4; ++c) out[c] = sum[c] / area;
}
}  // namespace

ReferenceMpi reference_mpi(std::span<const render::HostView> views,
                           const render::FocalStackSetup& setup) {
  const auto& s = setup.settings;
  const int w = setup.width_px, h = setup.height_px;
  ReferenceMpi mpi;
  mpi.planes.assign(size_t(s.mpi_planes), image::Image(w, h, 4));
  mpi.primary_plane.assign(size_t(w) * h, -1);
  const render::HostView& primary = views[0];
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float z = primary.depth.at(x, y, 0);
      if (primary.color.at(x, y, 3) > 0 && std::isfinite(z)) {
        const int k = plane_of(z, s);
        set_rgba(mpi.planes[size_t(k)], x, y, primary.color, x, y);
        mpi.primary_plane[size_t(y) * w + x] = k;
      }
    }
  const double f = setup.lens.focal_length_px();
  for (size_t v = 1; v < views.size(); ++v) {
    const render::HostView& view = views[v];
    for (int sy = 0; sy < h; ++sy)
      for (int sx = 0; sx < w; ++sx) {
        const float z = view.depth.at(sx, sy, 0);
        if (!(view.color.at(sx, sy, 3) > 0) || !std::isfinite(z)) continue;
        const int k = plane_of(z, s);
        const float d = float(s.mpi_far_D + k * ((s.mpi_near_D - s.mpi_far_D) / float(s.mpi_planes - 1)));
        // The primary sees the point at the secondary pixel minus the plane's disparity.
        const int x = int(std::floor(sx + 0.5f + float(f) * view.offset_m.x * d));
        const int y = int(std::floor(sy + 0.5f - float(f) * view.offset_m.y * d));
        if (x < 0 || y < 0 || x >= w || y >= h) continue;
        if (mpi.primary_plane[size_t(y) * w + x] <= k) continue;  // not occluded there
        image::Image& plane = mpi.planes[size_t(k)];
        if (plane.at(x, y, 3) == 0) set_rgba(plane, x, y, view.color, sx, sy);
      }
  }
  for (image::Image& plane : mpi.planes)
    for (float& v : plane.pixels) v = as_half(v);
  return mpi;
}

void reference_dilate(ReferenceMpi& mpi, const render::FocalStackSetup& setup) {
  const int r = setup.settings.dilation_size / 2;
  for (int it = 0; it < setup.settings.dilation_iterations; ++it)
    for (size_t k = 0; k < mpi.planes.size(); ++k) {
      const image::Image before = mpi.planes[k];
      for (int y = 0; y < before.height; ++y)
        for (int x = 0; x < before.width; ++x) {
          if (before.at(x, y, 3) > 0 || mpi.primary_plane[size_t(y) * before.width + x] <= int(k))
            continue;
          float sum[4] = {0, 0, 0, 0};
          int count = 0;
          for (int dy = -r; dy <= r; ++dy)
            for (int dx = -r; dx <= r; ++dx)
              if (inside(x + dx, y + dy, before) && before.at(x + dx, y + dy, 3) > 0) {
                for (int c = 0; c < 4; ++c) sum[c] += before.at(x + dx, y + dy, c);
                ++count;
              }
          if (count > 0)
            for (int c = 0; c < 4; ++c) mpi.planes[k].at(x, y, c) = as_half(sum[c] / float(count));
        }
    }
}

image::FocalStack reference_filter(const std::vector<image::Image>& planes,
                                   const render::FocalStackSetup& setup,
                                   std::vector<image::Image>* depth_D) {
  image::FocalStack stack;
  const double tolerance = render::occlusion_tolerance_D(setup.settings);
  for (double focus : setup.focus_D) {
    image::Image out(setup.width_px, setup.height_px, 4);
    image::Image depth(setup.width_px, setup.height_px, 1);
    for (size_t k = 0; k < planes.size(); ++k) {  // back to front
      const double plane_D = render::mpi_plane_D(setup.settings, int(k));
      const float radius = float(render::coc_radius_px(setup.lens, focus, plane_D));
      for (int y = 0; y < out.height; ++y)
        for (int x = 0; x < out.width; ++x) {
          if (!setup.real_depth_D.empty() &&
              setup.real_depth_D.at(x, y, 0) > float(plane_D + tolerance))
            continue;  // the real surface hides this plane here
          float layer[4];
          disk_average(planes[k], x, y, radius, layer);
          for (int c = 0; c < 4; ++c) out.at(x, y, c) = layer[c] + (1 - layer[3]) * out.at(x, y, c);
          depth.at(x, y, 0) = layer[3] * float(plane_D) + (1 - layer[3]) * depth.at(x, y, 0);
        }
    }
    stack.images.push_back(std::move(out));
    stack.focus_D.push_back(focus);
    if (depth_D) depth_D->push_back(std::move(depth));
  }
  return stack;
}

image::FocalStack reference_ddc(const render::HostView& view,
                                const render::FocalStackSetup& setup) {
  const auto& s = setup.settings;
  image::FocalStack stack;
  for (double focus : setup.focus_D) {
    image::Image out(setup.width_px, setup.height_px, 4);
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < out.width; ++x) {
        const float z = view.depth.at(x, y, 0);
        const double d = std::clamp(std::isfinite(z) ? 1.0 / z : 0.0, double(s.mpi_far_D),
                                    double(s.mpi_near_D));
        float px[4];
        disk_average(view.color, x, y, float(render::coc_radius_px(setup.lens, focus, d)), px);
        for (int c = 0; c < 4; ++c) out.at(x, y, c) = px[c];
      }
    stack.images.push_back(std::move(out));
    stack.focus_D.push_back(focus);
  }
  return stack;
}

}  // namespace mrfs::test
