#include "tests/render/mix_reference.h"

#include <algorithm>
#include <cmath>

#include "engine/render/focal_stack.h"

namespace mrfs::test {
namespace {
bool inside(int x, int y, const image::Image& img) {
  return x >= 0 && y >= 0 && x < img.width && y < img.height;
}

// Disk PSF weight sum of radius r (taps weighted clamp(r + 0.5 - d, 0, 1)), summed directly.
double disk_sum(double r) {
  double sum = 0;
  const int n = int(std::ceil(r + 1));
  for (int dy = -n; dy <= n; ++dy)
    for (int dx = -n; dx <= n; ++dx)
      sum += std::clamp(r + 0.5 - std::hypot(double(dx), double(dy)), 0.0, 1.0);
  return sum;
}

float sqrt_luma(const image::Image& img, int x, int y) {
  x = std::clamp(x, 0, img.width - 1);
  y = std::clamp(y, 0, img.height - 1);
  const float l = 0.2126f * std::max(img.at(x, y, 0), 0.0f) +
                  0.7152f * std::max(img.at(x, y, 1), 0.0f) +
                  0.0722f * std::max(img.at(x, y, 2), 0.0f);
  return std::sqrt(l);
}
}  // namespace

image::FocalStack reference_mix(const render::MixInputs& in, scene::MixMode mode) {
  const image::FocalStack& r = *in.rendered;
  image::FocalStack out;
  out.focus_D = r.focus_D;
  for (size_t i = 0; i < r.size(); ++i) {
    const image::Image& v = r.images[i];
    const image::Image& cap = in.captured->images[i];
    const double focus = r.focus_D[i];
    // The widest PSF at this focus, in whole pixels (as the GPU path's reach).
    double widest = 0.5;
    if (mode != scene::MixMode::over)
      for (float d : in.real_depth_D->pixels)
        widest = std::max(widest, render::coc_radius_px(in.lens, focus, d));
    const int reach = std::max(1, int(std::ceil(widest + 0.5)));
    image::Image mixed(v.width, v.height, 3);
    for (int y = 0; y < v.height; ++y)
      for (int x = 0; x < v.width; ++x) {
        float keep = 1.0f;  // of the virtual colour and alpha
        const float a = v.at(x, y, 3);
        if (mode != scene::MixMode::over && a > 1e-6f) {
          const double virtual_D = (*in.virtual_depth_D)[i].at(x, y, 0) / a;
          const double above = virtual_D + in.tolerance_D;
          double beta = 0;
          if (mode == scene::MixMode::phantom) {
            beta = in.real_depth_D->at(x, y, 0) > above ? 1 : 0;
          } else {
            for (int sy = y - reach; sy <= y + reach; ++sy)
              for (int sx = x - reach; sx <= x + reach; ++sx) {
                if (!inside(sx, sy, v)) continue;
                const double real_D = in.real_depth_D->at(sx, sy, 0);
                if (real_D <= above) continue;
                // The PSF radius in 1/16 px, at least half a pixel, at most reach - 0.5.
                const double coc = render::coc_radius_px(in.lens, focus, real_D);
                const double radius =
                    std::min(0.5 + std::round(std::max(coc - 0.5, 0.0) * 16) / 16, reach - 0.5);
                const double d = std::hypot(double(sx - x), double(sy - y));
                beta += std::clamp(radius + 0.5 - d, 0.0, 1.0) / disk_sum(radius);
              }
          }
          keep = float(1.0 - std::min(beta, 1.0));
        }
        for (int c = 0; c < 3; ++c)
          mixed.at(x, y, c) = keep * v.at(x, y, c) + (1 - keep * a) * cap.at(x, y, c);
      }
    out.images.push_back(std::move(mixed));
  }
  return out;
}

ReferenceDepthFromFocus reference_depth_from_focus(const image::FocalStack& stack,
                                                   const render::DepthFromFocusOptions& o) {
  const int w = stack.images[0].width, h = stack.images[0].height, n = int(stack.size());
  // Squared modified Laplacian per image.
  std::vector<image::Image> measure;
  for (const image::Image& img : stack.images) {
    image::Image m(w, h, 1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const float c = 2 * sqrt_luma(img, x, y);
        const float ml = std::abs(c - sqrt_luma(img, x - 1, y) - sqrt_luma(img, x + 1, y)) +
                         std::abs(c - sqrt_luma(img, x, y - 1) - sqrt_luma(img, x, y + 1));
        m.at(x, y, 0) = ml * ml;
      }
    measure.push_back(std::move(m));
  }
  const int k = o.window_px;
  const double noise = o.noise_per_px * (2 * k + 1) * (2 * k + 1);
  ReferenceDepthFromFocus out{image::Image(w, h, 1), image::Image(w, h, 1), image::Image(w, h, 4)};
  image::Image estimate(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::vector<double> fm(size_t(n), 0.0);
      for (int i = 0; i < n; ++i)
        for (int dy = -k; dy <= k; ++dy)
          for (int dx = -k; dx <= k; ++dx)
            fm[size_t(i)] += measure[size_t(i)].at(std::clamp(x + dx, 0, w - 1),
                                                   std::clamp(y + dy, 0, h - 1), 0);
      const int best = int(std::max_element(fm.begin(), fm.end()) - fm.begin());
      const double lowest = *std::min_element(fm.begin(), fm.end());
      double depth = stack.focus_D[size_t(best)];
      if (best > 0 && best < n - 1) {
        // The vertex of the parabola through the log measures of the peak and its neighbours.
        const double x0 = stack.focus_D[size_t(best - 1)], x1 = stack.focus_D[size_t(best)],
                     x2 = stack.focus_D[size_t(best + 1)];
        const double y0 = std::log(fm[size_t(best - 1)] + 1e-12),
                     y1 = std::log(fm[size_t(best)] + 1e-12),
                     y2 = std::log(fm[size_t(best + 1)] + 1e-12);
        const double s01 = (y1 - y0) / (x1 - x0), s12 = (y2 - y1) / (x2 - x1);
        const double a = (s12 - s01) / (x2 - x0);
        const double b = s01 - a * (x0 + x1);
        if (a < 0) depth = std::clamp(-b / (2 * a), std::min(x0, x2), std::max(x0, x2));
      }
      const double peak = fm[size_t(best)];
      const double confidence = (peak > 0 ? 1 - lowest / peak : 0) * peak / (peak + noise);
      estimate.at(x, y, 0) = float(depth);
      out.confidence.at(x, y, 0) = float(confidence);
      const image::Image sharp = image::to_rgba(stack.images[size_t(best)]);
      for (int c = 0; c < 4; ++c) out.all_in_focus.at(x, y, c) = sharp.at(x, y, c);
    }
  // Fill: joint bilateral passes at steps 1, 2, 4, ...; confident estimates fixed.
  struct State {
    float depth, weight;
    bool fixed;
  };
  std::vector<State> state(size_t(w) * h);
  // Kept: confident, and the confident estimates within edge_radius_px (itself included) span
  // at most max_step_D.
  auto confident = [&](int x, int y) { return out.confidence.at(x, y, 0) >= o.min_confidence; };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      bool kept = confident(x, y);
      if (kept) {
        float lo = estimate.at(x, y, 0), hi = lo;
        for (int dy = -o.edge_radius_px; dy <= o.edge_radius_px; ++dy)
          for (int dx = -o.edge_radius_px; dx <= o.edge_radius_px; ++dx) {
            const int qx = std::clamp(x + dx, 0, w - 1), qy = std::clamp(y + dy, 0, h - 1);
            if (!confident(qx, qy)) continue;
            lo = std::min(lo, estimate.at(qx, qy, 0));
            hi = std::max(hi, estimate.at(qx, qy, 0));
          }
        kept = hi - lo <= o.max_step_D;
      }
      state[size_t(y) * w + x] = {kept ? estimate.at(x, y, 0) : 0.0f, kept ? 1.0f : 0.0f, kept};
    }
  auto guide = [&](int x, int y, int c) { return std::sqrt(std::max(out.all_in_focus.at(x, y, c), 0.0f)); };
  for (int pass = 0; pass < o.fill_passes; ++pass) {
    const int step = 1 << pass;
    std::vector<State> next = state;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (state[size_t(y) * w + x].fixed) continue;
        double depth_sum = 0, weight_sum = 0, similarity_sum = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = x + dx * step, qy = y + dy * step;
            if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            double d2 = 0;
            for (int c = 0; c < 3; ++c) d2 += std::pow(guide(qx, qy, c) - guide(x, y, c), 2);
            const double similarity = std::exp(-d2 / (2.0 * o.fill_sigma * o.fill_sigma));
            const State& t = state[size_t(qy) * w + qx];
            depth_sum += similarity * t.weight * t.depth;
            weight_sum += similarity * t.weight;
            similarity_sum += similarity;
          }
        next[size_t(y) * w + x] = {weight_sum > 0 ? float(depth_sum / weight_sum) : 0.0f,
                                   float(weight_sum / similarity_sum), false};
      }
    state = std::move(next);
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const State& s = state[size_t(y) * w + x];
      out.depth_D.at(x, y, 0) = s.weight > 0 ? s.depth : 0.0f;
    }
  return out;
}

}  // namespace mrfs::test
