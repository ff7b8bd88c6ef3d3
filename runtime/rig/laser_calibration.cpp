#include "runtime/rig/laser_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <regex>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/file_io.h"
#include "engine/image/plot.h"
#include "engine/image/png_io.h"

namespace mrfs::rig {

namespace fs = std::filesystem;
using core::make_error;

LensSchedule calibration_schedule(double response_ms) {
  LensSchedule s;
  s.focus_D = {0.5, 3.5};
  s.order = SweepOrder::sawtooth;
  s.frame_rate_hz = 30;
  s.exposure_ms = 10;
  s.sigmoid_steepness = 6;  // gentle ends: the spot still moves just before and after a level
  s.lens.response_ms = response_ms;
  return s;
}

std::vector<LaserImage> simulate_laser_images(const LaserSimulation& sim,
                                              std::span<const double> phases_ms) {
  std::vector<LaserImage> out;
  std::mt19937 rng(sim.seed);
  std::normal_distribution<float> noise(0.0f, float(sim.noise_sigma));
  const double dir = sim.direction_deg * M_PI / 180.0;
  const double cx = sim.width / 2.0, cy = sim.height / 2.0;
  const double r = 4 * sim.spot_sigma_px;
  for (double phase : phases_ms) {
    LensSchedule s = sim.schedule;
    s.trigger_phase_ms = phase;
    const Window w = exposure_window(s, sim.frame);
    constexpr double step_s = 0.05e-3;
    std::vector<double> times;
    for (double t = w.open_s + step_s / 2; t < w.close_s; t += step_s) times.push_back(t);
    const std::vector<double> lens = lens_D_at(s, times);
    const double reference_D = frame_focus_D(s, sim.frame);
    std::vector<float> exposure(size_t(sim.width) * sim.height, 0.0f);
    const float amount = float(sim.intensity_per_ms * step_s * 1e3);
    for (double d : lens) {
      const double px = cx + std::cos(dir) * sim.px_per_D * (d - reference_D);
      const double py = cy + std::sin(dir) * sim.px_per_D * (d - reference_D);
      for (int y = std::max(0, int(py - r)); y <= std::min(sim.height - 1, int(py + r)); ++y)
        for (int x = std::max(0, int(px - r)); x <= std::min(sim.width - 1, int(px + r)); ++x) {
          const double dx = x + 0.5 - px, dy = y + 0.5 - py;
          exposure[size_t(y) * sim.width + x] +=
              amount *
              float(std::exp(-(dx * dx + dy * dy) / (2 * sim.spot_sigma_px * sim.spot_sigma_px)));
        }
    }
    LaserImage li;
    li.phase_ms = phase;
    li.image = image::Image(sim.width, sim.height, 1);
    for (size_t i = 0; i < exposure.size(); ++i) {
      float v = std::min(1.0f, float(sim.background) + exposure[i]);  // the sensor saturates
      if (sim.noise_sigma > 0) v += noise(rng);
      li.image.pixels[i] = std::round(std::clamp(v, 0.0f, 1.0f) * 255.0f) / 255.0f;
    }
    char name[48];
    std::snprintf(name, sizeof name, "phase_%.3fms.png", phase);
    li.name = name;
    out.push_back(std::move(li));
  }
  return out;
}

core::Result<double> measure_line_length(const image::Image& img) {
  if (img.empty()) return make_error("empty image");
  cv::Mat grey(img.height, img.width, CV_32F);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      float sum = 0;
      const int c = std::min(img.channels, 3);
      for (int k = 0; k < c; ++k) sum += img.at(x, y, k);
      grey.at<float>(y, x) = sum / float(c);
    }
  cv::GaussianBlur(grey, grey, cv::Size(5, 5), 1.0);
  std::vector<float> values(grey.begin<float>(), grey.end<float>());
  std::nth_element(values.begin(), values.begin() + long(values.size() / 2), values.end());
  const float background = values[values.size() / 2];
  double peak = 0;
  cv::minMaxLoc(grey, nullptr, &peak);
  if (peak - background < 0.1) return make_error("no laser spot stands out from the background");
  // A low threshold keeps the faint trail the moving spot leaves (the still end saturates).
  cv::Mat mask = grey > background + 0.25f * float(peak - background);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return make_error("no laser spot found");
  const auto largest = std::max_element(contours.begin(), contours.end(), [](auto& a, auto& b) {
    return cv::contourArea(a) < cv::contourArea(b);
  });
  if (largest->size() < 5) return make_error("the laser spot is too small to fit an ellipse");
  const cv::RotatedRect ellipse = cv::fitEllipse(*largest);
  return double(std::max(ellipse.size.width, ellipse.size.height));
}

namespace {

// The phase between samples i and i + 1 at which the length crosses `level` (linear).
double crossing(const std::vector<PhaseSample>& s, size_t i, double level) {
  const double l0 = s[i].length_px, l1 = s[i + 1].length_px;
  const double f = l1 == l0 ? 0.5 : (level - l0) / (l1 - l0);
  return s[i].phase_ms + std::clamp(f, 0.0, 1.0) * (s[i + 1].phase_ms - s[i].phase_ms);
}

}  // namespace

core::Result<LensCalibration> calibrate_response_time(std::span<const LaserImage> images) {
  LensCalibration cal;
  for (const LaserImage& li : images) {
    auto length = measure_line_length(li.image);
    if (!length) return make_error(li.name + ": " + length.error().message);
    cal.sweep.push_back({li.phase_ms, length.value(), li.name});
  }
  std::sort(cal.sweep.begin(), cal.sweep.end(),
            [](const PhaseSample& a, const PhaseSample& b) { return a.phase_ms < b.phase_ms; });
  for (size_t i = 1; i < cal.sweep.size(); ++i)
    if (cal.sweep[i].phase_ms == cal.sweep[i - 1].phase_ms)
      return make_error(cal.sweep[i].name + ": phase " + std::to_string(cal.sweep[i].phase_ms) +
                        " ms appears twice");
  if (cal.sweep.size() < 5) return make_error("calibration needs at least 5 phases");
  const auto shortest = std::min_element(
      cal.sweep.begin(), cal.sweep.end(),
      [](const PhaseSample& a, const PhaseSample& b) { return a.length_px < b.length_px; });
  const size_t m = size_t(shortest - cal.sweep.begin());
  cal.min_length_px = shortest->length_px;
  // Within a millisecond or so of t_r the spot barely moves (the sigmoid's ends are flat), so
  // the lengths have a floor rather than a sharp minimum. The estimate is the middle of the
  // floor: where the length rises above it by 2-6 px on either side, averaged over the levels.
  double sum = 0;
  int levels = 0;
  for (double rise = 2.0; rise <= 6.0; rise += 1.0) {
    const double level = cal.min_length_px + rise;
    size_t left = m, right = m;
    while (left > 0 && cal.sweep[left - 1].length_px < level) --left;
    while (right + 1 < cal.sweep.size() && cal.sweep[right + 1].length_px < level) ++right;
    if (left == 0 || right + 1 == cal.sweep.size()) continue;  // the sweep does not reach it
    sum += 0.5 * (crossing(cal.sweep, left - 1, level) + crossing(cal.sweep, right, level));
    ++levels;
  }
  if (levels == 0)
    return make_error(
        "calibration: the line never grows by 2 px on both sides of the shortest "
        "(at " +
        std::to_string(shortest->phase_ms) + " ms); sweep the phase over a wider range");
  const double best_t = sum / levels;
  cal.response_ms = best_t;
  return cal;
}

core::Result<std::vector<LaserImage>> load_laser_images(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return make_error(folder.string() + ": not a folder");
  std::map<std::string, double> sidecar;
  const fs::path csv = folder / "phases.csv";
  if (fs::exists(csv, ec)) {
    std::ifstream in(csv);
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      if (line.empty() || line.rfind("file", 0) == 0) continue;
      const size_t comma = line.find(',');
      char* end = nullptr;
      const double phase =
          comma == std::string::npos ? NAN : std::strtod(line.c_str() + comma + 1, &end);
      if (comma == std::string::npos || !std::isfinite(phase) || end == line.c_str() + comma + 1)
        return make_error(csv.string() + ":" + std::to_string(number) + ": expected file,phase_ms");
      sidecar[line.substr(0, comma)] = phase;
    }
  }
  const std::regex phase_in_name(R"(([0-9]+(\.[0-9]+)?)\s*ms)");
  std::vector<LaserImage> out;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (e.is_regular_file() && e.path().extension() == ".png") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    LaserImage li;
    li.name = f.filename().string();
    std::smatch match;
    if (sidecar.count(li.name))
      li.phase_ms = sidecar.at(li.name);
    else if (std::regex_search(li.name, match, phase_in_name)) {
      // strtod, not stod: a digit run too long for a double is this file's error, not a throw.
      li.phase_ms = std::strtod(match[1].str().c_str(), nullptr);
      if (!std::isfinite(li.phase_ms) || li.phase_ms > 1e6)
        return make_error(f.string() + ": the phase in the name, " + match[1].str().substr(0, 40) +
                          " ms, is not a trigger phase (0-1e6 ms)");
    } else
      return make_error(f.string() +
                        ": no phase in the name (e.g. phase_4.25ms.png) or in phases.csv");
    auto img = image::read_png(f, image::PngEncoding::raw);
    if (!img) return img.error();
    li.image = std::move(img.value());
    out.push_back(std::move(li));
  }
  if (out.empty()) return make_error(folder.string() + ": no PNG laser images");
  return out;
}

std::string calibration_to_json(const LensCalibration& c) {
  nlohmann::ordered_json sweep = nlohmann::ordered_json::array();
  for (const PhaseSample& s : c.sweep)
    sweep.push_back({{"phase_ms", s.phase_ms}, {"length_px", s.length_px}, {"image", s.name}});
  nlohmann::ordered_json j = {{"format", "mrfs.lens_calibration"},
                              {"method", "laser line length against trigger phase"},
                              {"response_ms", c.response_ms},
                              {"min_length_px", c.min_length_px},
                              {"sweep", sweep}};
  return j.dump(2) + "\n";
}

core::Result<double> read_calibration_response_ms(const fs::path& path) {
  auto text = core::read_text_file(path);
  if (!text) return text.error();
  const auto j = nlohmann::json::parse(text.value(), nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("response_ms") ||
      !j["response_ms"].is_number())
    return make_error(path.string() + ": not a lens calibration (needs a number response_ms)");
  const double t = j["response_ms"].get<double>();
  if (!(t >= 0) || t > 1000) return make_error(path.string() + ": response_ms outside 0..1000");
  return t;
}

image::Image plot_calibration(const LensCalibration& c) {
  image::PlotSeries measured{"line length", {}, {}, {0.1f, 0.3f, 0.8f}, false, true};
  for (const PhaseSample& s : c.sweep) {
    measured.x.push_back(s.phase_ms);
    measured.y.push_back(s.length_px);
  }
  double top = 0;
  for (double y : measured.y) top = std::max(top, y);
  image::PlotSeries estimate{
      "t_r estimate", {c.response_ms, c.response_ms}, {0, top}, {0.85f, 0.2f, 0.1f}, true, false};
  image::PlotOptions o;
  o.title = "Laser calibration: t_r = " + std::to_string(c.response_ms).substr(0, 5) + " ms";
  o.x_label = "trigger phase (ms)";
  o.y_label = "line length (px)";
  o.y_min = 0;
  const image::PlotSeries series[] = {measured, estimate};
  return image::plot_lines(series, o);
}

}  // namespace mrfs::rig
