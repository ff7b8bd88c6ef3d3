// Small helpers the evaluations and benchmarks share for their reports.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/image/image.h"

namespace mrfs::eval {

// v with `digits` decimals.
inline std::string fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// v rounded to `digits` decimals, as a number (for JSON).
inline double round_to(double v, int digits) {
  const double f = std::pow(10.0, digits);
  return std::round(v * f) / f;
}

// Linear light clamped to [0, 1] and sRGB-encoded, channels kept: what the metrics compare.
inline image::Image srgb(const image::Image& linear) {
  image::Image out = linear;
  for (float& v : out.pixels) v = image::linear_to_srgb(std::clamp(v, 0.0f, 1.0f));
  return out;
}

// The median (upper middle for an even count); 0 for none.
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Creates the report folder (and its parents) if a path is given.
inline core::Status ensure_folder(const std::filesystem::path& folder) {
  if (folder.empty()) return core::ok_status();
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec) return core::make_error(folder.string() + ": " + ec.message());
  return core::ok_status();
}

}  // namespace mrfs::eval
