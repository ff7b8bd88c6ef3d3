// Line plots rendered to images (axes, ticks, labels, legend), for evaluation reports: a few
// series of (x, y) points each. Text uses a built-in stroke font, so no font files are needed.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "engine/image/image.h"

namespace mrfs::image {

struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
  std::array<float, 3> color{0.1f, 0.3f, 0.8f};  // display (sRGB) values in [0, 1]
  bool dashed = false;
  bool markers = false;  // a small square at every point
};

struct PlotOptions {
  std::string title, x_label, y_label;
  int width_px = 640;
  int height_px = 420;
  std::optional<double> x_min, x_max, y_min, y_max;  // default: the data's range
};

// An RGB image of display (sRGB-encoded) values in [0, 1]: write it with PngEncoding::raw.
Image plot_lines(std::span<const PlotSeries> series, const PlotOptions& options);

// Round tick positions covering [lo, hi] (about `target` of them).
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

}  // namespace mrfs::image
