#include "runtime/rig/lens_schedule.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"

namespace mrfs::rig {

using core::make_error;

core::Status validate(const LensSchedule& s) {
  auto bad = [](const std::string& m) -> core::Status { return make_error("lens schedule: " + m); };
  if (s.focus_D.empty()) return bad("focus_D: needs at least one focus distance");
  for (double d : s.focus_D)
    if (!std::isfinite(d) || d < 0) return bad("focus_D: distances must be finite and >= 0 D");
  if (!(s.frame_rate_hz > 0) || s.frame_rate_hz > 10000)
    return bad("frame_rate_hz: must be in (0, 10000]");
  if (!(s.exposure_ms > 0) || !(s.exposure_ms < s.period_ms()))
    return bad("exposure_ms: must be positive and shorter than the frame period (" +
               std::to_string(s.period_ms()) + " ms)");
  if (!(s.sigmoid_steepness > 0) || !std::isfinite(s.sigmoid_steepness))
    return bad("sigmoid_steepness: must be positive");
  if (!(s.trigger_phase_ms >= 0) || !(s.trigger_phase_ms < s.period_ms()))
    return bad("trigger_phase_ms: must lie in [0, frame period)");
  if (!(s.trigger_pulse_ms >= 0) || s.trigger_pulse_ms >= s.period_ms())
    return bad("trigger_pulse_ms: must lie in [0, frame period)");
  const LensResponse& r = s.lens;
  if (!(r.response_ms >= 0) || r.response_ms > 1000)
    return bad("lens.response_ms: must lie in [0, 1000]");
  if (r.model == LensResponseModel::first_order && !(r.tau_ms > 0))
    return bad("lens.tau_ms: must be positive");
  if (r.model == LensResponseModel::second_order && (!(r.natural_hz > 0) || !(r.damping > 0)))
    return bad("lens.natural_hz and lens.damping: must be positive");
  if (!std::isfinite(s.volts_per_D) || !std::isfinite(s.volts_offset))
    return bad("volts_per_D / volts_offset: must be finite");
  return core::ok_status();
}

size_t focus_index(const LensSchedule& s, uint64_t frame) {
  const size_t n = s.focus_D.size();
  const size_t i = size_t(frame % n);
  const bool reversed = s.order == SweepOrder::alternate && (frame / n) % 2 == 1;
  return reversed ? n - 1 - i : i;
}

double frame_focus_D(const LensSchedule& s, uint64_t frame) {
  return s.focus_D[focus_index(s, frame)];
}

namespace {

// The logistic curve scaled and shifted so that it runs from exactly 0 at u = 0 to 1 at u = 1.
double unit_sigmoid(double u, double steepness) {
  auto logistic = [&](double x) { return 1.0 / (1.0 + std::exp(-steepness * (x - 0.5))); };
  const double lo = logistic(0), hi = logistic(1);
  return (logistic(u) - lo) / (hi - lo);
}

constexpr double integration_step_s = 10e-6;

// Integrates the response model along ascending times; `state` carries it between calls.
struct ResponseIntegrator {
  const LensSchedule& s;
  double t = 0;
  double x = 0, v = 0;  // focal power and its rate

  explicit ResponseIntegrator(const LensSchedule& schedule) : s(schedule), x(schedule.focus_D[0]) {}

  double input(double time) const { return drive_D(s, time - s.lens.response_ms * 1e-3); }

  void step(double dt) {
    const double u = input(t + dt);
    if (s.lens.model == LensResponseModel::first_order) {
      x += (u - x) * (1.0 - std::exp(-dt / (s.lens.tau_ms * 1e-3)));
    } else {
      const double w = 2.0 * M_PI * s.lens.natural_hz;
      v += dt * (w * w * (u - x) - 2.0 * s.lens.damping * w * v);
      x += dt * v;
    }
    t += dt;
  }

  double at(double time) {
    if (s.lens.model == LensResponseModel::delay) return input(time);
    if (time <= 0) return s.focus_D[0];
    while (t + integration_step_s <= time) step(integration_step_s);
    if (time > t) step(time - t);
    return x;
  }
};

}  // namespace

double drive_D(const LensSchedule& s, double t_s) {
  if (t_s <= 0) return s.focus_D[focus_index(s, 0)];
  const double period = s.period_ms() * 1e-3;
  const uint64_t k = uint64_t(std::floor(t_s / period));
  const double in_period = t_s - double(k) * period;
  const double from = frame_focus_D(s, k);
  const double flat = s.exposure_ms * 1e-3;
  if (in_period <= flat) return from;
  const double to = frame_focus_D(s, k + 1);
  const double u = (in_period - flat) / (period - flat);
  return from + (to - from) * unit_sigmoid(u, s.sigmoid_steepness);
}

double lens_D(const LensSchedule& s, double t_s) {
  ResponseIntegrator integrator(s);
  return integrator.at(t_s);
}

std::vector<double> lens_D_at(const LensSchedule& s, std::span<const double> times_s) {
  ResponseIntegrator integrator(s);
  std::vector<double> out;
  out.reserve(times_s.size());
  for (double t : times_s) out.push_back(integrator.at(t));
  return out;
}

bool trigger_high(const LensSchedule& s, double t_s) {
  const double period = s.period_ms() * 1e-3;
  const double pulse = (s.trigger_pulse_ms > 0 ? s.trigger_pulse_ms : s.exposure_ms) * 1e-3;
  double since = std::fmod(t_s - s.trigger_phase_ms * 1e-3, period);
  if (since < 0) since += period;
  return t_s >= s.trigger_phase_ms * 1e-3 && since < pulse;
}

Window exposure_window(const LensSchedule& s, uint64_t frame) {
  const double open = double(frame) * s.period_ms() * 1e-3 + s.trigger_phase_ms * 1e-3;
  return {open, open + s.exposure_ms * 1e-3};
}

core::Result<SampledSignal> sample_signal(const LensSchedule& s, double rate_hz,
                                          double duration_s) {
  if (auto v = validate(s); !v) return v.error();
  if (!(rate_hz > 0) || !(duration_s > 0))
    return make_error("signal sampling: rate and duration must be positive");
  const double count = std::floor(duration_s * rate_hz);
  if (count < 1 || count > 1e8)
    return make_error("signal sampling: " + std::to_string(count) +
                      " samples; must be between 1 and 1e8");
  SampledSignal out;
  out.rate_hz = rate_hz;
  const size_t n = size_t(count);
  out.t_s.resize(n);
  for (size_t i = 0; i < n; ++i) out.t_s[i] = double(i) / rate_hz;
  out.lens_D = lens_D_at(s, out.t_s);
  out.drive_D.resize(n);
  out.drive_V.resize(n);
  out.trigger.resize(n);
  for (size_t i = 0; i < n; ++i) {
    out.drive_D[i] = drive_D(s, out.t_s[i]);
    out.drive_V[i] = s.volts_offset + s.volts_per_D * out.drive_D[i];
    out.trigger[i] = trigger_high(s, out.t_s[i]) ? 1 : 0;
  }
  return out;
}

core::Status write_signal_csv(const std::filesystem::path& path, const SampledSignal& signal) {
  return core::write_atomically(path, [&](const std::filesystem::path& tmp) -> core::Status {
    std::FILE* f = std::fopen(tmp.c_str(), "w");
    if (!f) return make_error(tmp.string() + ": cannot open for writing");
    std::fputs("t_s,drive_D,drive_V,trigger,lens_D\n", f);
    for (size_t i = 0; i < signal.t_s.size(); ++i)
      std::fprintf(f, "%.9f,%.6f,%.6f,%d,%.6f\n", signal.t_s[i], signal.drive_D[i],
                   signal.drive_V[i], int(signal.trigger[i]), signal.lens_D[i]);
    const bool failed = std::ferror(f) != 0;
    if (std::fclose(f) != 0 || failed) return make_error(tmp.string() + ": write failed");
    return core::ok_status();
  });
}

std::vector<int16_t> dac_codes(std::span<const double> volts, double full_scale_V) {
  std::vector<int16_t> codes(volts.size());
  for (size_t i = 0; i < volts.size(); ++i)
    codes[i] = int16_t(std::lround(std::clamp(volts[i] / full_scale_V, -1.0, 1.0) * 32767.0));
  return codes;
}

namespace {

core::Status write_codes(const std::filesystem::path& path, const std::vector<int16_t>& codes) {
  return core::write_atomically(path, [&](const std::filesystem::path& tmp) -> core::Status {
    std::ofstream out(tmp, std::ios::binary);
    for (int16_t c : codes) {
      const uint16_t u = uint16_t(c);
      const char bytes[2] = {char(u & 0xff), char(u >> 8)};  // little endian on every host
      out.write(bytes, 2);
    }
    out.close();
    if (!out) return make_error(tmp.string() + ": write failed");
    return core::ok_status();
  });
}

}  // namespace

core::Status write_signal_binary(const std::filesystem::path& drive_path,
                                 const std::filesystem::path& trigger_path,
                                 const SampledSignal& signal, double full_scale_V) {
  if (!(full_scale_V > 0)) return make_error("waveform export: full scale must be positive");
  for (double v : signal.drive_V)
    if (std::abs(v) > full_scale_V)
      return make_error("waveform export: drive of " + std::to_string(v) +
                        " V exceeds the full scale of " + std::to_string(full_scale_V) + " V");
  if (auto s = write_codes(drive_path, dac_codes(signal.drive_V, full_scale_V)); !s) return s;
  std::vector<int16_t> trigger(signal.trigger.size());
  for (size_t i = 0; i < trigger.size(); ++i) trigger[i] = signal.trigger[i] ? 32767 : 0;
  return write_codes(trigger_path, trigger);
}

namespace {
const char* model_name(LensResponseModel m) {
  switch (m) {
    case LensResponseModel::delay:
      return "delay";
    case LensResponseModel::first_order:
      return "first_order";
    case LensResponseModel::second_order:
      return "second_order";
  }
  return "delay";
}
}  // namespace

std::string schedule_to_json(const LensSchedule& s) {
  nlohmann::ordered_json j = {
      {"focus_D", s.focus_D},
      {"order", s.order == SweepOrder::alternate ? "alternate" : "sawtooth"},
      {"frame_rate_hz", s.frame_rate_hz},
      {"exposure_ms", s.exposure_ms},
      {"sigmoid_steepness", s.sigmoid_steepness},
      {"trigger_phase_ms", s.trigger_phase_ms},
      {"trigger_pulse_ms", s.trigger_pulse_ms},
      {"lens",
       {{"model", model_name(s.lens.model)},
        {"response_ms", s.lens.response_ms},
        {"tau_ms", s.lens.tau_ms},
        {"natural_hz", s.lens.natural_hz},
        {"damping", s.lens.damping}}},
      {"volts_per_D", s.volts_per_D},
      {"volts_offset", s.volts_offset}};
  return j.dump(2) + "\n";
}

core::Result<LensSchedule> schedule_from_json(const std::string& text, const std::string& where) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return make_error(where + ": not a JSON object");
  LensSchedule s;
  std::string field;  // the one being read, named in a type error
  try {
    for (const auto& [key, value] : j.items()) {
      field = key;
      if (key == "focus_D")
        s.focus_D = value.get<std::vector<double>>();
      else if (key == "order") {
        const std::string o = value.get<std::string>();
        if (o != "alternate" && o != "sawtooth")
          return make_error(where + ": order: '" + o + "' is not alternate or sawtooth");
        s.order = o == "alternate" ? SweepOrder::alternate : SweepOrder::sawtooth;
      } else if (key == "frame_rate_hz")
        s.frame_rate_hz = value.get<double>();
      else if (key == "exposure_ms")
        s.exposure_ms = value.get<double>();
      else if (key == "sigmoid_steepness")
        s.sigmoid_steepness = value.get<double>();
      else if (key == "trigger_phase_ms")
        s.trigger_phase_ms = value.get<double>();
      else if (key == "trigger_pulse_ms")
        s.trigger_pulse_ms = value.get<double>();
      else if (key == "volts_per_D")
        s.volts_per_D = value.get<double>();
      else if (key == "volts_offset")
        s.volts_offset = value.get<double>();
      else if (key == "lens") {
        if (!value.is_object()) return make_error(where + ": lens: must be an object");
        for (const auto& [k, v] : value.items()) {
          field = "lens." + k;
          if (k == "model") {
            const std::string m = v.get<std::string>();
            if (m == "delay")
              s.lens.model = LensResponseModel::delay;
            else if (m == "first_order")
              s.lens.model = LensResponseModel::first_order;
            else if (m == "second_order")
              s.lens.model = LensResponseModel::second_order;
            else
              return make_error(where + ": lens.model: '" + m +
                                "' is not delay, first_order or second_order");
          } else if (k == "response_ms")
            s.lens.response_ms = v.get<double>();
          else if (k == "tau_ms")
            s.lens.tau_ms = v.get<double>();
          else if (k == "natural_hz")
            s.lens.natural_hz = v.get<double>();
          else if (k == "damping")
            s.lens.damping = v.get<double>();
          else
            return make_error(where + ": lens." + k + ": unknown field");
        }
      } else {
        return make_error(where + ": " + key + ": unknown field");
      }
    }
  } catch (const nlohmann::json::exception& e) {
    // e.what() is "[json.exception.type_error.302] type must be number, but is string".
    const std::string what = e.what();
    const size_t text = what.find("] ");
    return make_error(where + ": " + field + ": " +
                      (text == std::string::npos ? what : what.substr(text + 2)));
  }
  if (auto v = validate(s); !v) return make_error(where + ": " + v.error().message);
  return s;
}

}  // namespace mrfs::rig
