#include "engine/image/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
#include <stb_easy_font.h>
#pragma GCC diagnostic pop

namespace mrfs::image {
namespace {
using Color = std::array<float, 3>;
constexpr Color black{0, 0, 0}, grey{0.85f, 0.85f, 0.85f}, dark_grey{0.35f, 0.35f, 0.35f};

struct Canvas {
  Image img;
  void dot(int x, int y, const Color& c, int size = 2) {
    for (int dy = 0; dy < size; ++dy)
      for (int dx = 0; dx < size; ++dx) {
        const int px = x + dx - size / 2, py = y + dy - size / 2;
        if (px < 0 || py < 0 || px >= img.width || py >= img.height) continue;
        for (int ch = 0; ch < 3; ++ch) img.at(px, py, ch) = c[size_t(ch)];
      }
  }
  void line(double x0, double y0, double x1, double y1, const Color& c, int size = 2,
            bool dashed = false) {
    const double length = std::hypot(x1 - x0, y1 - y0);
    const int steps = std::max(1, int(length * 2));
    for (int i = 0; i <= steps; ++i) {
      const double t = double(i) / steps;
      if (dashed && int(t * length / 6.0) % 2 == 1) continue;
      dot(int(std::lround(x0 + t * (x1 - x0))), int(std::lround(y0 + t * (y1 - y0))), c, size);
    }
  }
  // Text with its top-left corner at (x, y), `scale` pixels per font unit.
  void text(int x, int y, const std::string& s, const Color& c, int scale = 1) {
    static char buffer[99999];
    const int quads =
        stb_easy_font_print(0, 0, const_cast<char*>(s.c_str()), nullptr, buffer, sizeof buffer);
    const float* v = reinterpret_cast<const float*>(buffer);
    for (int q = 0; q < quads; ++q) {
      const float* quad = v + q * 16;  // 4 vertices of x, y, z, colour (4 floats each)
      const int qx0 = int(quad[0]), qy0 = int(quad[1]), qx1 = int(quad[8]), qy1 = int(quad[9]);
      for (int yy = qy0 * scale; yy < qy1 * scale; ++yy)
        for (int xx = qx0 * scale; xx < qx1 * scale; ++xx) dot(x + xx, y + yy, c, 1);
    }
  }
};

int text_width(const std::string& s, int scale) {
  return stb_easy_font_width(const_cast<char*>(s.c_str())) * scale;
}

std::string label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}
}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(1, target);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * magnitude >= raw) {
      step = m * magnitude;
      break;
    }
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step)
    ticks.push_back(t);
  return ticks;
}

Image plot_lines(std::span<const PlotSeries> series, const PlotOptions& o) {
  Canvas c{Image(o.width_px, o.height_px, 3, 1.0f)};
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
  for (const PlotSeries& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_lo = std::min(x_lo, s.x[i]), x_hi = std::max(x_hi, s.x[i]);
      y_lo = std::min(y_lo, s.y[i]), y_hi = std::max(y_hi, s.y[i]);
    }
  if (x_lo > x_hi) x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;
  x_lo = o.x_min.value_or(x_lo), x_hi = o.x_max.value_or(x_hi);
  y_lo = o.y_min.value_or(y_lo), y_hi = o.y_max.value_or(y_hi);
  if (x_hi <= x_lo) x_hi = x_lo + 1;
  if (y_hi <= y_lo) y_hi = y_lo + 1;
  const int left = 64, right = 16, top = 34, bottom = 50;
  const int plot_w = o.width_px - left - right, plot_h = o.height_px - top - bottom;
  auto px = [&](double x) { return left + (x - x_lo) / (x_hi - x_lo) * plot_w; };
  auto py = [&](double y) { return top + plot_h - (y - y_lo) / (y_hi - y_lo) * plot_h; };

  for (double t : nice_ticks(x_lo, x_hi)) {
    c.line(px(t), top, px(t), top + plot_h, grey, 1);
    const std::string s = label(t);
    c.text(int(px(t)) - text_width(s, 1) / 2, top + plot_h + 6, s, dark_grey);
  }
  for (double t : nice_ticks(y_lo, y_hi)) {
    c.line(left, py(t), left + plot_w, py(t), grey, 1);
    const std::string s = label(t);
    c.text(left - 6 - text_width(s, 1), int(py(t)) - 3, s, dark_grey);
  }
  c.line(left, top + plot_h, left + plot_w, top + plot_h, black, 1);
  c.line(left, top, left, top + plot_h, black, 1);
  c.text(left + plot_w / 2 - text_width(o.title, 2) / 2, 8, o.title, black, 2);
  c.text(left + plot_w / 2 - text_width(o.x_label, 1) / 2, o.height_px - 22, o.x_label, black);
  c.text(4, top - 14, o.y_label, black);

  // Series, clipped to the plot area by skipping points outside it.
  for (const PlotSeries& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      auto inside = [&](size_t k) {
        return std::isfinite(s.y[k]) && s.y[k] >= y_lo - 1e-9 && s.y[k] <= y_hi + 1e-9 &&
               s.x[k] >= x_lo - 1e-9 && s.x[k] <= x_hi + 1e-9;
      };
      if (!inside(i)) continue;
      if (s.markers) c.dot(int(px(s.x[i])), int(py(s.y[i])), s.color, 5);
      if (i + 1 < s.x.size() && inside(i + 1))
        c.line(px(s.x[i]), py(s.y[i]), px(s.x[i + 1]), py(s.y[i + 1]), s.color, 2, s.dashed);
    }
  // Legend, top right inside the plot, on white so that lines under it do not cross the text.
  int widest = 0;
  for (const PlotSeries& s : series) widest = std::max(widest, text_width(s.name, 1));
  const int box_x = left + plot_w - widest - 40, box_h = 14 * int(series.size()) + 6;
  for (int y = top + 2; y < top + 2 + box_h; ++y)
    for (int x = box_x; x < left + plot_w - 2; ++x) c.dot(x, y, {1, 1, 1}, 1);
  int ly = top + 6;
  for (const PlotSeries& s : series) {
    const int w = text_width(s.name, 1);
    const int lx = left + plot_w - w - 34;
    c.line(lx, ly + 3, lx + 22, ly + 3, s.color, 2, s.dashed);
    c.text(lx + 28, ly, s.name, black);
    ly += 14;
  }
  return c.img;
}

}  // namespace mrfs::image
