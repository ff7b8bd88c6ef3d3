#include "tests/motion/motion_reference.h"

#include <algorithm>
#include <cmath>
#include <optional>

namespace mrfs::test {

using motion::FlowField;

namespace {

uint32_t hash(uint32_t v) {
  const uint32_t state = v * 747796405u + 2891336453u;
  const uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

float random_value(int x, int y, int step, int stream, uint32_t seed) {
  const uint32_t h =
      hash(uint32_t(x) ^ hash(uint32_t(y) ^ hash(uint32_t(step * 4 + stream) ^ seed)));
  return float(h & 0xffffu) / 32767.5f - 1.0f;
}

int clampi(int v, int lo, int hi) {
  return std::min(std::max(v, lo), hi);
}

}  // namespace

namespace {

// One pyramid level, as patchmatch.comp runs it: integer offsets from zero (init null) or from
// init, refined by the level's steps; then, if asked, the Lucas-Kanade step.
FlowField reference_level(const std::vector<float>& la, const std::vector<float>& lb, int w, int h,
                          const FlowField* init, const motion::PatchMatchOptions& o,
                          bool subpixel) {
  const int r = o.patch_size / 2, stride = motion::patch_stride_at(o, w);
  auto cost = [&](int x, int y, int ox, int oy) {
    float sum = 0;
    for (int dy = -r; dy <= r; dy += stride)
      for (int dx = -r; dx <= r; dx += stride) {
        const int ax = clampi(x + dx, 0, w - 1), ay = clampi(y + dy, 0, h - 1);
        const int bx = clampi(x + ox + dx, 0, w - 1), by = clampi(y + oy + dy, 0, h - 1);
        const float d = la[size_t(ay) * w + ax] - lb[size_t(by) * w + bx];
        sum += d * d;
      }
    return sum;
  };
  std::vector<int> fx(size_t(w) * h, 0), fy(size_t(w) * h, 0);
  std::vector<float> c(size_t(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * w + x;
      if (init) {
        fx[i] = clampi(x + int(init->at(x, y, 0)), 0, w - 1) - x;
        fy[i] = clampi(y + int(init->at(x, y, 1)), 0, h - 1) - y;
      }
      c[i] = cost(x, y, fx[i], fy[i]);
    }
  const int steps = init ? o.refine_steps : o.jump_steps;
  for (int step = 0; step < steps; ++step) {
    const motion::PatchMatchStep s = motion::patchmatch_step(o, w, h, init == nullptr, step);
    std::vector<int> nx = fx, ny = fy;
    std::vector<float> nc = c;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const size_t i = size_t(y) * w + x;
        int bx = fx[i], by = fy[i];
        float best = c[i];
        const int ddx[4] = {-s.jump, s.jump, 0, 0}, ddy[4] = {0, 0, -s.jump, s.jump};
        for (int k = 0; k < 4; ++k) {
          const int qx = x + ddx[k], qy = y + ddy[k];
          if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
          const size_t q = size_t(qy) * w + qx;
          const int ox = clampi(x + fx[q], 0, w - 1) - x, oy = clampi(y + fy[q], 0, h - 1) - y;
          if (ox == bx && oy == by) continue;
          const float cc = cost(x, y, ox, oy);
          if (cc < best) {
            best = cc;
            bx = ox;
            by = oy;
          }
        }
        const float rx = random_value(x, y, step, 0, o.seed),
                    ry = random_value(x, y, step, 1, o.seed);
        const int ox = clampi(x + bx + int(std::nearbyint(rx * float(s.search))), 0, w - 1) - x;
        const int oy = clampi(y + by + int(std::nearbyint(ry * float(s.search))), 0, h - 1) - y;
        if (ox != bx || oy != by) {
          const float cc = cost(x, y, ox, oy);
          if (cc < best) {
            best = cc;
            bx = ox;
            by = oy;
          }
        }
        nx[i] = bx;
        ny[i] = by;
        nc[i] = best;
      }
    fx = nx;
    fy = ny;
    c = nc;
  }
  FlowField out(w, h, 2);
  for (size_t i = 0; i < fx.size(); ++i) {
    out.pixels[2 * i] = float(fx[i]);
    out.pixels[2 * i + 1] = float(fy[i]);
  }
  if (!subpixel) return out;
  auto lb_at = [&](int x, int y) {
    return lb[size_t(clampi(y, 0, h - 1)) * w + clampi(x, 0, w - 1)];
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * w + x;
      float hxx = 0, hxy = 0, hyy = 0, bx = 0, by = 0;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int ax = clampi(x + dx, 0, w - 1), ay = clampi(y + dy, 0, h - 1);
          const int qx = x + fx[i] + dx, qy = y + fy[i] + dy;
          const float gx = 0.5f * (lb_at(qx + 1, qy) - lb_at(qx - 1, qy));
          const float gy = 0.5f * (lb_at(qx, qy + 1) - lb_at(qx, qy - 1));
          const float e = lb_at(qx, qy) - la[size_t(ay) * w + ax];
          hxx += gx * gx;
          hxy += gx * gy;
          hyy += gy * gy;
          bx += gx * e;
          by += gy * e;
        }
      const float det = hxx * hyy - hxy * hxy;
      const float trace = std::max(hxx + hyy, 1e-12f);
      if (!(det > 1e-8f * trace * trace)) continue;
      out.pixels[2 * i] += std::clamp(-(hyy * bx - hxy * by) / det, -1.0f, 1.0f);
      out.pixels[2 * i + 1] += std::clamp(-(hxx * by - hxy * bx) / det, -1.0f, 1.0f);
    }
  return out;
}

}  // namespace

FlowField reference_patchmatch(const image::Image& a, const image::Image& b,
                               const motion::PatchMatchOptions& o) {
  const auto sizes = motion::pyramid_sizes(o, a.width, a.height);
  const auto la = motion::luma_pyramid(a, sizes), lb = motion::luma_pyramid(b, sizes);
  std::optional<FlowField> field;
  for (size_t l = sizes.size(); l-- > 0;) {
    const auto [w, h] = sizes[l];
    std::optional<FlowField> init;
    if (field) init = motion::upsample_offsets(*field, w, h);
    field = reference_level(la[l], lb[l], w, h, init ? &*init : nullptr, o, l == 0 && o.subpixel);
  }
  return std::move(*field);
}

namespace {

// Bilinear sample of a c-channel image at x (clamped to the image), into out[0..c).
void sample(const image::Image& img, float x, float y, float* out) {
  x = std::clamp(x, 0.0f, float(img.width - 1));
  y = std::clamp(y, 0.0f, float(img.height - 1));
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  const float tx = x - float(x0), ty = y - float(y0);
  auto at = [&](int xx, int yy, int c) {
    return img.at(clampi(xx, 0, img.width - 1), clampi(yy, 0, img.height - 1), c);
  };
  for (int c = 0; c < img.channels; ++c) {
    const float top = at(x0, y0, c) + (at(x0 + 1, y0, c) - at(x0, y0, c)) * tx;
    const float bottom = at(x0, y0 + 1, c) + (at(x0 + 1, y0 + 1, c) - at(x0, y0 + 1, c)) * tx;
    out[c] = top + (bottom - top) * ty;
  }
}

}  // namespace

FlowField reference_concatenate(const FlowField& ab, const FlowField& bc) {
  FlowField out(ab.width, ab.height, 2);
  for (int y = 0; y < ab.height; ++y)
    for (int x = 0; x < ab.width; ++x) {
      const float fx = ab.at(x, y, 0), fy = ab.at(x, y, 1);
      float s[2];
      sample(bc, float(x) + fx, float(y) + fy, s);
      out.at(x, y, 0) = fx + s[0];
      out.at(x, y, 1) = fy + s[1];
    }
  return out;
}

image::Image reference_remap(const image::Image& src, const FlowField& flow) {
  const image::Image rgb = image::to_rgb(src);
  image::Image out(src.width, src.height, 4);
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) {
      const float tx = float(x) + flow.at(x, y, 0), ty = float(y) + flow.at(x, y, 1);
      float s[3];
      sample(rgb, tx, ty, s);
      const bool outside =
          tx < -0.5f || ty < -0.5f || tx > float(src.width) - 0.5f || ty > float(src.height) - 0.5f;
      for (int c = 0; c < 3; ++c) out.at(x, y, c) = s[c];
      out.at(x, y, 3) = outside ? 0.0f : 1.0f;
    }
  return out;
}

image::Image textured(int width, int height, float dx, float dy, uint32_t seed) {
  // Noise on a coarse lattice, interpolated smoothly: features a few pixels across.
  auto lattice = [&](int x, int y, int c) {
    return float(hash(uint32_t(x) * 73856093u ^ uint32_t(y) * 19349663u ^ uint32_t(c) * 83492791u ^
                      seed) &
                 0xffffu) /
           65535.0f;
  };
  image::Image img(width, height, 3);
  const float cell = 3.0f;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const float u = (float(x) - dx) / cell + 100.0f, v = (float(y) - dy) / cell + 100.0f;
      const int u0 = int(std::floor(u)), v0 = int(std::floor(v));
      const float tu = u - float(u0), tv = v - float(v0);
      const float su = tu * tu * (3 - 2 * tu), sv = tv * tv * (3 - 2 * tv);
      for (int c = 0; c < 3; ++c) {
        const float top = lattice(u0, v0, c) + (lattice(u0 + 1, v0, c) - lattice(u0, v0, c)) * su;
        const float bottom =
            lattice(u0, v0 + 1, c) + (lattice(u0 + 1, v0 + 1, c) - lattice(u0, v0 + 1, c)) * su;
        img.at(x, y, c) = top + (bottom - top) * sv;
      }
    }
  return img;
}

}  // namespace mrfs::test
