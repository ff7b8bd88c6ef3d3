#include "runtime/display/layout.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"

namespace mrfs::display {
using core::make_error;
using json = nlohmann::ordered_json;

namespace {
constexpr const char* solver_names[] = {"weighted_sart", "sart", "fourier"};

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// Reads one field of a layout file if present; wrong types and values name the field.
template <typename T>
std::string read_field(const json& doc, const char* name, T& out) {
  if (!doc.contains(name)) return {};
  const json& v = doc[name];
  if constexpr (std::is_same_v<T, int>) {
    if (!v.is_number_integer()) return std::string(name) + " must be an integer";
    out = v.get<int>();
  } else {
    if (!v.is_number()) return std::string(name) + " must be a number";
    out = v.get<double>();
  }
  return {};
}
}  // namespace

const char* solver_name(Solver solver) {
  return solver_names[int(solver)];
}

core::Result<Solver> solver_from_name(const std::string& name) {
  for (int i = 0; i < 3; ++i)
    if (name == solver_names[i]) return Solver(i);
  return make_error("unknown solver '" + name + "' (weighted_sart, sart or fourier)");
}

core::Status validate(const Layout& l) {
  auto bad = [](const std::string& why) { return core::Status(make_error("layout: " + why)); };
  if (l.panels < 1 || l.panels > 3)
    return bad("panels is " + std::to_string(l.panels) + "; a display has 1 (varifocal) to 3");
  if (!(l.volume_D >= 0) || (l.panels > 1 && l.volume_D <= 0))
    return bad("volume_D must be > 0 for " + std::to_string(l.panels) + " panels");
  if (l.panels == 1 && l.volume_D != 0) return bad("volume_D must be 0 for one panel (varifocal)");
  if (!(l.ftl_min_D >= 0 && l.ftl_max_D > l.ftl_min_D))
    return bad("the FTL range [ftl_min_D, ftl_max_D] must satisfy 0 <= min < max");
  if (l.volume_D > l.ftl_max_D - l.ftl_min_D)
    return bad("volume_D " + number(l.volume_D) + " D does not fit the FTL range " +
               number(l.ftl_min_D) + "-" + number(l.ftl_max_D) + " D");
  if (!(l.center_D >= l.ftl_min_D && l.center_D <= l.ftl_max_D))
    return bad("center_D " + number(l.center_D) + " D lies outside the FTL range " +
               number(l.ftl_min_D) + "-" + number(l.ftl_max_D) + " D");
  if (l.center_D - 0.5 * l.volume_D < 0)
    return bad("the volume reaches beyond optical infinity (center_D - volume_D / 2 < 0)");
  if (l.panel_width_px < 1 || l.panel_height_px < 1 || l.processing_width_px < 1 ||
      l.processing_height_px < 1)
    return bad("panel and processing sizes must be positive");
  if (!(l.fov_x_deg > 0 && l.fov_x_deg < 170 && l.fov_y_deg > 0 && l.fov_y_deg < 170))
    return bad("fov_x_deg and fov_y_deg must lie in (0, 170)");
  if (!(l.pupil_mm > 0 && l.pupil_mm <= 10)) return bad("pupil_mm must lie in (0, 10]");
  if (!(l.stack_spacing_D > 0 && l.stack_spacing_D <= 1))
    return bad("stack_spacing_D must lie in (0, 1]");
  if (l.iterations < 0 || l.iterations > 10000) return bad("iterations must lie in [0, 10000]");
  if (l.iterations == 0 && l.solver != Solver::fourier)
    return bad("SART needs at least one iteration");
  if (!(l.max_value > 0)) return bad("max_value must be > 0");
  if (l.weighted_iterations < 0 || l.weighted_iterations > 10000)
    return bad("weighted_iterations must lie in [0, 10000]");
  if (!(l.fourier_regularization >= 0 && l.fourier_regularization <= 100))
    return bad("fourier_regularization must lie in [0, 100]");
  return core::ok_status();
}

std::string layout_name(const Layout& l) {
  char buf[32];
  if (l.panels == 1) return "varifocal";
  std::snprintf(buf, sizeof buf, "%dL-%.1fD", l.panels, l.volume_D);
  return buf;
}

std::vector<double> panel_positions_D(const Layout& l) {
  std::vector<double> p;
  for (int k = 0; k < l.panels; ++k)
    p.push_back(l.panels == 1 ? l.center_D
                              : l.center_D + 0.5 * l.volume_D - l.volume_D * k / (l.panels - 1));
  return p;
}

std::vector<double> stack_focus_D(const Layout& l) {
  const double near_D = l.center_D + 0.5 * l.volume_D;
  const double far_D = l.center_D - 0.5 * l.volume_D;
  std::vector<double> f;
  // Steps are counted, not accumulated, and rounding (a float 0.6 / 0.1 is 6.0000001) is
  // forgiven, so that 0.6 D in 0.1 D steps gives exactly 7 distances.
  const int steps = int(std::ceil(l.volume_D / l.stack_spacing_D - 1e-4));
  for (int i = 0; i <= steps; ++i) f.push_back(std::max(far_D, near_D - i * l.stack_spacing_D));
  return f;
}

double panel_spacing_D(const Layout& l) {
  return l.panels > 1 ? l.volume_D / (l.panels - 1) : 0.0;
}

optics::LensModel eye_model(const Layout& l) {
  optics::LensModel eye;
  eye.aperture_m = l.pupil_mm * 1e-3;
  eye.fov_y_deg = l.fov_y_deg;
  eye.height_px = l.processing_height_px;
  return eye;
}

Layout centred_at(Layout l, double vergence_D) {
  l.center_D = std::clamp(vergence_D, std::max(l.ftl_min_D, 0.5 * l.volume_D), l.ftl_max_D);
  return l;
}

core::Result<Layout> layout_from_json(const std::string& text, const std::string& source) {
  json doc = json::parse(text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object())
    return make_error(source + ": not a JSON object (a display layout file)");
  Layout l;
  std::string solver = solver_name(l.solver);
  // The fields a layout file may hold are those layout_to_json writes.
  static const json known = json::parse(layout_to_json(Layout{}));
  for (const auto& [key, value] : doc.items())
    if (!known.contains(key)) return make_error(source + ": unknown field '" + key + "'");
  std::string why;
  for (auto r :
       {read_field(doc, "panels", l.panels), read_field(doc, "volume_D", l.volume_D),
        read_field(doc, "center_D", l.center_D), read_field(doc, "ftl_min_D", l.ftl_min_D),
        read_field(doc, "ftl_max_D", l.ftl_max_D),
        read_field(doc, "panel_width_px", l.panel_width_px),
        read_field(doc, "panel_height_px", l.panel_height_px),
        read_field(doc, "fov_x_deg", l.fov_x_deg), read_field(doc, "fov_y_deg", l.fov_y_deg),
        read_field(doc, "processing_width_px", l.processing_width_px),
        read_field(doc, "processing_height_px", l.processing_height_px),
        read_field(doc, "pupil_mm", l.pupil_mm),
        read_field(doc, "stack_spacing_D", l.stack_spacing_D),
        read_field(doc, "iterations", l.iterations), read_field(doc, "max_value", l.max_value),
        read_field(doc, "fourier_regularization", l.fourier_regularization),
        read_field(doc, "weighted_iterations", l.weighted_iterations)})
    if (why.empty()) why = r;
  if (!why.empty()) return make_error(source + ": " + why);
  if (doc.contains("solver")) {
    if (!doc["solver"].is_string()) return make_error(source + ": solver must be a string");
    auto s = solver_from_name(doc["solver"].get<std::string>());
    if (!s) return make_error(source + ": " + s.error().message);
    l.solver = s.value();
  }
  if (auto s = validate(l); !s) return make_error(source + ": " + s.error().message);
  return l;
}

core::Result<Layout> load_layout(const std::filesystem::path& path) {
  auto text = core::read_text_file(path);
  if (!text) return text.error();
  return layout_from_json(text.value(), path.string());
}

std::string layout_to_json(const Layout& l) {
  json doc = {{"panels", l.panels},
              {"volume_D", l.volume_D},
              {"center_D", l.center_D},
              {"ftl_min_D", l.ftl_min_D},
              {"ftl_max_D", l.ftl_max_D},
              {"panel_width_px", l.panel_width_px},
              {"panel_height_px", l.panel_height_px},
              {"fov_x_deg", l.fov_x_deg},
              {"fov_y_deg", l.fov_y_deg},
              {"processing_width_px", l.processing_width_px},
              {"processing_height_px", l.processing_height_px},
              {"pupil_mm", l.pupil_mm},
              {"stack_spacing_D", l.stack_spacing_D},
              {"solver", solver_name(l.solver)},
              {"iterations", l.iterations},
              {"weighted_iterations", l.weighted_iterations},
              {"max_value", l.max_value},
              {"fourier_regularization", l.fourier_regularization}};
  return doc.dump(2) + "\n";
}

core::Status save_layout(const std::filesystem::path& path, const Layout& layout) {
  if (auto s = validate(layout); !s) return s;
  return core::write_text_file_atomically(path, layout_to_json(layout));
}

core::Result<image::FocalStack> resample_stack(const image::FocalStack& source,
                                               const std::vector<double>& focus_D) {
  if (source.size() == 0) return make_error("the focal stack is empty");
  for (const auto& img : source.images)
    if (!img.same_shape(source.images[0]))
      return make_error("the focal stack's images differ in size or channels");
  const auto [lo, hi] = std::minmax_element(source.focus_D.begin(), source.focus_D.end());
  image::FocalStack out;
  for (double f : focus_D) {
    if (!std::isfinite(f) || f < *lo - 1e-6 || f > *hi + 1e-6)
      return make_error("the focal stack covers " + number(*lo) + "-" + number(*hi) +
                        " D, not the focus distance " + number(f) + " D the display volume needs");
    // The nearest source image on each side of f (they coincide when f is a source distance).
    size_t below = 0, above = 0;
    double below_gap = 1e9, above_gap = 1e9;
    for (size_t i = 0; i < source.size(); ++i) {
      const double d = source.focus_D[i] - f;
      if (d <= 1e-6 && -d < below_gap) below_gap = -d, below = i;
      if (d >= -1e-6 && d < above_gap) above_gap = d, above = i;
    }
    const double span = below_gap + above_gap;
    const float t = span > 1e-9 ? float(below_gap / span) : 0.0f;  // weight of `above`
    image::Image img = source.images[below];
    const auto& other = source.images[above].pixels;
    for (size_t i = 0; i < img.pixels.size(); ++i)
      img.pixels[i] = (1.0f - t) * img.pixels[i] + t * other[i];
    out.images.push_back(std::move(img));
    out.focus_D.push_back(f);
  }
  return out;
}

}  // namespace mrfs::display
