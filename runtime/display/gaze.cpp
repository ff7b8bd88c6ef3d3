#include "runtime/display/gaze.h"

#include "engine/core/numbers.h"
#include "runtime/display/pupil_network.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <map>
#include <random>
#include <sstream>

#include "engine/core/file_io.h"

namespace mrfs::display {
using core::make_error;

double VergenceSmoother::add(int64_t t_ns, double vergence_D) {
  const double tau_s = options_.time_constant_ms * 1e-3;
  const bool restart = !last_t_ns_ || (t_ns - *last_t_ns_) * 1e-6 > options_.gap_ms;
  if (restart || tau_s <= 0) {
    filtered_D_ = vergence_D;
  } else {
    const double dt_s = (t_ns - *last_t_ns_) * 1e-9;
    filtered_D_ += (1.0 - std::exp(-dt_s / tau_s)) * (vergence_D - filtered_D_);
  }
  last_t_ns_ = t_ns;
  return filtered_D_;
}

namespace {
// Splits one CSV line; fields may be quoted (Pupil's base_data is), quotes doubled inside.
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"')
        fields.back() += '"', ++i;
      else if (c == '"')
        quoted = false;
      else
        fields.back() += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else if (c != '\r') {
      fields.back() += c;
    }
  }
  return fields;
}

}  // namespace

// A CSV file as a header (column name -> index) and rows, each with its line number.
struct RecordedGaze::Table {
  std::map<std::string, size_t> columns;
  std::vector<std::pair<int, std::vector<std::string>>> rows;
};

core::Result<RecordedGaze::Table> RecordedGaze::read_table(const std::filesystem::path& path) {
  auto text = core::read_text_file(path);
  if (!text) return text.error();
  std::istringstream in(text.value());
  std::string line;
  Table csv;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line == "\r") continue;
    auto fields = split_csv(line);
    if (csv.columns.empty()) {
      for (size_t i = 0; i < fields.size(); ++i) csv.columns[fields[i]] = i;
      continue;
    }
    csv.rows.emplace_back(number, std::move(fields));
  }
  if (csv.columns.empty()) return make_error(path.string() + ": empty file, no CSV header");
  return csv;
}

namespace {
enum class Number { ok, empty, not_finite, malformed };

// Parses a field as a double: empty and "nan"/"inf" are reported apart from text that is not
// a number at all.
Number parse(const std::string& field, double& out) {
  std::string s = field;
  s.erase(0, s.find_first_not_of(' '));
  s.erase(s.find_last_not_of(' ') + 1);
  if (s.empty()) return Number::empty;
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, out);
  if (ec != std::errc() || ptr != end) {
    std::string lower = s;
    for (char& c : lower) c = char(std::tolower(c));
    if (lower == "nan" || lower == "-nan" || lower == "inf" || lower == "-inf") {
      out = std::nan("");
      return Number::not_finite;
    }
    return Number::malformed;
  }
  return std::isfinite(out) ? Number::ok : Number::not_finite;
}

// Turns (time, vergence) rows into samples: checks order, smooths, counts what was skipped.
struct TraceBuilder {
  GazeTraceOptions options;
  std::string source;
  std::vector<GazeSample> samples;
  double first_t_s = std::nan("");
  double last_t_s = -1e300;
  VergenceSmoother smoother{options};

  // Call for every data row in file order, valid or not, so that out-of-order times anywhere
  // are found.
  core::Status add(int line, double t_s, std::optional<double> vergence_D, double confidence) {
    if (std::isnan(first_t_s)) first_t_s = t_s;
    if (t_s < last_t_s)
      return make_error(source + ":" + std::to_string(line) + ": time " + std::to_string(t_s) +
                        " s goes back from " + std::to_string(last_t_s) +
                        " s; gaze traces must be in time order");
    last_t_s = t_s;
    if (!vergence_D) return core::ok_status();
    const auto since_first_ns = core::to_int64((t_s - first_t_s) * 1e9);
    if (!since_first_ns)
      return make_error(source + ":" + std::to_string(line) + ": time " + std::to_string(t_s) +
                        " s is not a time this trace can hold");
    const int64_t t_ns = *since_first_ns;
    const double filtered_D = smoother.add(t_ns, *vergence_D);
    samples.push_back({t_ns, filtered_D, confidence});
    return core::ok_status();
  }
};

std::string field_error(const std::string& source, int line, const std::string& column,
                        const std::string& value) {
  return source + ":" + std::to_string(line) + ": " + column + " is '" + value + "', not a number";
}
}  // namespace

double vergence_from_rays_D(const double p0[3], const double d0[3], const double p1[3],
                            const double d1[3]) {
  auto dot = [](const double* a, const double* b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  };
  double w[3] = {p0[0] - p1[0], p0[1] - p1[1], p0[2] - p1[2]};
  const double a = dot(d0, d0), b = dot(d0, d1), c = dot(d1, d1), d = dot(d0, w), e = dot(d1, w);
  const double denom = a * c - b * b;
  if (denom <= 1e-12 * a * c) return 0.0;  // parallel: looking at infinity
  const double s = (b * e - c * d) / denom, t = (a * e - b * d) / denom;
  if (s <= 0 || t <= 0) return 0.0;  // the rays diverge: nearest approach behind the eyes
  double meet[3], mid[3];
  for (int i = 0; i < 3; ++i) {
    meet[i] = 0.5 * (p0[i] + s * d0[i] + p1[i] + t * d1[i]);
    mid[i] = 0.5 * (p0[i] + p1[i]);
  }
  const double dist_mm =
      std::sqrt((meet[0] - mid[0]) * (meet[0] - mid[0]) + (meet[1] - mid[1]) * (meet[1] - mid[1]) +
                (meet[2] - mid[2]) * (meet[2] - mid[2]));
  return dist_mm > 0 ? 1000.0 / dist_mm : 0.0;
}

core::Result<std::unique_ptr<RecordedGaze>> RecordedGaze::load_pupil_labs(
    const std::filesystem::path& path, const GazeTraceOptions& options) {
  auto csv = read_table(path);
  if (!csv) return csv.error();
  return from_pupil_labs(csv.value(), path.string(), options);
}

core::Result<std::unique_ptr<RecordedGaze>> RecordedGaze::from_pupil_labs(
    const Table& csv, const std::string& source, const GazeTraceOptions& options) {
  auto column = [&](const std::string& name) -> std::optional<size_t> {
    auto it = csv.columns.find(name);
    if (it == csv.columns.end()) return std::nullopt;
    return it->second;
  };
  for (const char* required : {"gaze_timestamp", "confidence"})
    if (!column(required))
      return make_error(source + ": no '" + std::string(required) +
                        "' column (expected Pupil Player's gaze_positions.csv)");
  std::vector<std::string> ray_columns;  // eye 0 centre, normal, eye 1 centre, normal
  for (const char* group : {"eye_center0_3d_", "gaze_normal0_", "eye_center1_3d_", "gaze_normal1_"})
    for (const char* axis : {"x", "y", "z"}) ray_columns.push_back(std::string(group) + axis);
  const std::vector<std::string> point_columns = {"gaze_point_3d_x", "gaze_point_3d_y",
                                                  "gaze_point_3d_z"};
  auto has_all = [&](const std::vector<std::string>& names) {
    return std::all_of(names.begin(), names.end(), [&](const auto& n) { return bool(column(n)); });
  };
  const bool rays = has_all(ray_columns), point = has_all(point_columns);
  if (!rays && !point)
    return make_error(source +
                      ": neither eye_center{0,1}_3d_* with gaze_normal{0,1}_* nor "
                      "gaze_point_3d_* columns: no vergence can be computed");

  auto trace = std::unique_ptr<RecordedGaze>(new RecordedGaze);
  TraceBuilder builder{options, source, {}};
  for (const auto& row : csv.rows) {
    // Named, not structured bindings: the lambda below captures them (clang 14 cannot).
    const int line = row.first;
    const std::vector<std::string>& fields = row.second;
    ++trace->stats_.rows;
    // Reads named columns; a missing field or NaN makes the row invalid, text is an error.
    auto read = [&](const std::vector<std::string>& names, double* out) -> core::Result<bool> {
      for (size_t i = 0; i < names.size(); ++i) {
        const size_t c = *column(names[i]);
        const std::string value = c < fields.size() ? fields[c] : "";
        const Number n = parse(value, out[i]);
        if (n == Number::malformed) return make_error(field_error(source, line, names[i], value));
        if (n != Number::ok) return false;
      }
      return true;
    };
    double t_s, confidence;
    auto t_ok = read({"gaze_timestamp"}, &t_s);
    if (!t_ok) return t_ok.error();
    if (!t_ok.value())
      return make_error(source + ":" + std::to_string(line) +
                        ": gaze_timestamp is empty or not finite");
    auto c_ok = read({"confidence"}, &confidence);
    if (!c_ok) return c_ok.error();
    std::optional<double> vergence;
    if (!c_ok.value()) {
      ++trace->stats_.invalid;
    } else if (confidence < options.min_confidence) {
      ++trace->stats_.low_confidence;
    } else {
      double geometry[12];
      auto ray_ok = rays ? read(ray_columns, geometry) : core::Result<bool>(false);
      if (!ray_ok) return ray_ok.error();
      if (ray_ok.value()) {
        vergence = vergence_from_rays_D(geometry, geometry + 3, geometry + 6, geometry + 9);
      } else {
        auto point_ok = point ? read(point_columns, geometry) : core::Result<bool>(false);
        if (!point_ok) return point_ok.error();
        const double dist =
            point_ok.value() ? std::hypot(geometry[0], geometry[1], geometry[2]) : 0;
        if (dist > 0) vergence = 1000.0 / dist;
      }
      if (!vergence) ++trace->stats_.invalid;
    }
    if (auto s = builder.add(line, t_s, vergence, confidence); !s) return s.error();
  }
  trace->samples_ = std::move(builder.samples);
  trace->stats_.used = int(trace->samples_.size());
  trace->description_ = "Pupil Labs gaze " + source;
  if (trace->samples_.empty())
    return make_error(source + ": no usable gaze samples (" + std::to_string(trace->stats_.rows) +
                      " rows, " + std::to_string(trace->stats_.low_confidence) +
                      " below confidence " + std::to_string(options.min_confidence) + ")");
  return trace;
}

core::Result<std::unique_ptr<RecordedGaze>> RecordedGaze::load_plain(
    const std::filesystem::path& path, const GazeTraceOptions& options) {
  auto csv = read_table(path);
  if (!csv) return csv.error();
  return from_plain(csv.value(), path.string(), options);
}

core::Result<std::unique_ptr<RecordedGaze>> RecordedGaze::from_plain(
    const Table& csv, const std::string& source, const GazeTraceOptions& options) {
  const auto& cols = csv.columns;
  if (!cols.count("t_s") || !cols.count("vergence_D"))
    return make_error(source + ": the header must name t_s and vergence_D");
  const size_t t_col = cols.at("t_s"), v_col = cols.at("vergence_D");
  auto trace = std::unique_ptr<RecordedGaze>(new RecordedGaze);
  TraceBuilder builder{options, source, {}};
  for (const auto& [line, fields] : csv.rows) {
    ++trace->stats_.rows;
    const std::string t_text = t_col < fields.size() ? fields[t_col] : "";
    const std::string v_text = v_col < fields.size() ? fields[v_col] : "";
    double t_s, v;
    if (parse(t_text, t_s) != Number::ok)
      return make_error(source + ":" + std::to_string(line) + ": t_s is '" + t_text +
                        "', not a finite number");
    const Number n = parse(v_text, v);
    if (n == Number::malformed) return make_error(field_error(source, line, "vergence_D", v_text));
    std::optional<double> vergence;
    if (n == Number::ok && v < 0)
      return make_error(source + ":" + std::to_string(line) + ": vergence_D " + v_text +
                        " is negative");
    if (n == Number::ok)
      vergence = v;
    else
      ++trace->stats_.invalid;
    if (auto s = builder.add(line, t_s, vergence, 1.0); !s) return s.error();
  }
  trace->samples_ = std::move(builder.samples);
  trace->stats_.used = int(trace->samples_.size());
  trace->description_ = "vergence trace " + source;
  if (trace->samples_.empty()) return make_error(source + ": no usable vergence samples");
  return trace;
}

core::Result<std::unique_ptr<RecordedGaze>> RecordedGaze::load(const std::filesystem::path& path,
                                                               const GazeTraceOptions& options) {
  auto csv = read_table(path);  // read once, then told apart by the header
  if (!csv) return csv.error();
  if (csv.value().columns.count("gaze_timestamp"))
    return from_pupil_labs(csv.value(), path.string(), options);
  return from_plain(csv.value(), path.string(), options);
}

std::optional<GazeSample> RecordedGaze::sample_at(int64_t t_ns) {
  auto it = std::upper_bound(samples_.begin(), samples_.end(), t_ns,
                             [](int64_t t, const GazeSample& s) { return t < s.t_ns; });
  if (it == samples_.begin()) return std::nullopt;
  return *(it - 1);
}

SimulatedTracker::SimulatedTracker(std::function<double(int64_t)> truth, double bias_D,
                                   double noise_D, double rate_hz, uint32_t seed)
    : truth_(std::move(truth)),
      bias_D_(bias_D),
      noise_D_(noise_D),
      period_ns_(1e9 / rate_hz),
      seed_(seed) {}

std::optional<GazeSample> SimulatedTracker::sample_at(int64_t t_ns) {
  if (t_ns < 0) return std::nullopt;
  const int64_t index = int64_t(std::floor(double(t_ns) / period_ns_));
  const int64_t at = int64_t(index * period_ns_);
  // Noise drawn from the sample index, so a sample reads the same however often it is asked.
  std::mt19937 rng(seed_ * 2654435761u ^ uint32_t(index) ^ uint32_t(index >> 32));
  std::normal_distribution<double> noise(0.0, 1.0);
  const double measured = truth_(at) + bias_D_ + noise_D_ * noise(rng);
  return GazeSample{at, std::max(0.0, measured), 1.0};
}

std::string SimulatedTracker::describe() const {
  char buf[96];
  std::snprintf(buf, sizeof buf, "simulated tracker (bias %.2f D, noise %.2f D, %.0f Hz)", bias_D_,
                noise_D_, 1e9 / period_ns_);
  return buf;
}

const char* gaze_state_name(GazeState state) {
  switch (state) {
    case GazeState::tracking:
      return "tracking";
    case GazeState::holding:
      return "holding";
    case GazeState::fallback:
      return "fallback";
  }
  return "?";
}

GazeController::GazeController(Layout layout, GazeControllerSettings settings)
    : layout_(std::move(layout)), settings_(settings) {}

void set_layout(DisplayState& state, const Layout& layout) {
  state.layout = layout;
  state.panel_D = panel_positions_D(layout);
  state.stack_focus_D = stack_focus_D(layout);
}

DisplayState keep_within(const DisplayState& state, double far_D, double near_D) {
  const double half = 0.5 * state.layout.volume_D;
  const double lo = far_D + half, hi = near_D - half;
  const double c = state.layout.center_D;
  const double to = lo > hi ? 0.5 * (far_D + near_D) : std::clamp(c, lo, hi);
  if (std::abs(to - c) < 1e-9) return state;
  DisplayState out = state;
  Layout moved = state.layout;
  moved.center_D = to;
  set_layout(out, moved);
  out.clamped = true;
  return out;
}

DisplayState GazeController::update(EyeTracker& tracker, int64_t t_ns) {
  const auto s = tracker.sample_at(t_ns);
  if (s && std::isfinite(s->vergence_D) && s->vergence_D >= 0 &&
      (!last_valid_ || s->t_ns >= last_valid_->t_ns))
    last_valid_ = s;
  DisplayState out;
  const double age_ms = last_valid_ ? (t_ns - last_valid_->t_ns) * 1e-6 : 1e300;
  if (age_ms <= settings_.max_age_ms) {
    out.state = GazeState::tracking;
    out.measured_vergence_D = last_valid_->vergence_D;
  } else if (age_ms <= settings_.hold_ms) {
    out.state = GazeState::holding;
    out.measured_vergence_D = last_valid_->vergence_D;
  } else {
    out.state = GazeState::fallback;
    out.measured_vergence_D = settings_.default_vergence_D;
  }
  set_layout(out, centred_at(layout_, out.measured_vergence_D));
  return out;
}

std::string FixedGaze::describe() const {
  return "fixed vergence " + std::to_string(vergence_D_) + " D";
}

namespace {
// Comma-separated finite numbers; nothing if any part is not one.
std::optional<std::vector<double>> numbers(const std::string& text) {
  std::vector<double> out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string part = text.substr(start, comma - start);
    char* end = nullptr;
    const double v = std::strtod(part.c_str(), &end);
    if (part.empty() || *end != '\0' || !std::isfinite(v)) return std::nullopt;
    out.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}
}  // namespace

core::Result<std::unique_ptr<EyeTracker>> open_eye_tracker(const std::string& spec) {
  const size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  const std::string forms = "fixed:D, sim:D[,BIAS,NOISE], trace:FILE or pupil:HOST[:PORT]";
  if (kind == "trace") {
    if (rest.empty()) return core::make_error("--gaze: 'trace:' names no file");
    auto trace = RecordedGaze::load(rest);
    if (!trace) return trace.error();
    return std::unique_ptr<EyeTracker>(std::move(trace.value()));
  }
  if (kind == "fixed" || kind == "sim") {
    const auto v = numbers(rest);
    const size_t most = kind == "fixed" ? 1 : 3;
    if (!v || v->empty() || v->size() > most || (*v)[0] < 0)
      return core::make_error("--gaze: '" + spec + "' is not " +
                              (kind == "fixed" ? "fixed:D" : "sim:D[,BIAS,NOISE]") +
                              " with D >= 0 diopters");
    if (kind == "fixed") return std::unique_ptr<EyeTracker>(std::make_unique<FixedGaze>((*v)[0]));
    const double truth = (*v)[0], bias = v->size() > 1 ? (*v)[1] : 0.0,
                 noise = v->size() > 2 ? (*v)[2] : 0.0;
    if (noise < 0) return core::make_error("--gaze: '" + spec + "': NOISE must not be negative");
    return std::unique_ptr<EyeTracker>(std::make_unique<SimulatedTracker>(
        [truth](int64_t) { return truth; }, bias, noise));
  }
  if (kind == "pupil") {
    auto address = parse_pupil_address(rest.empty() ? "127.0.0.1" : rest);
    if (!address) return address.error();
    auto tracker = PupilNetworkTracker::connect(address.value());
    if (!tracker) return tracker.error();
    return std::unique_ptr<EyeTracker>(std::move(tracker.value()));
  }
  return core::make_error("--gaze: '" + spec + "' is not " + forms);
}

}  // namespace mrfs::display
