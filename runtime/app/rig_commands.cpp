// The capture-rig verbs: record, calibrate lens, signal, bench capture.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "engine/core/file_io.h"
#include "engine/image/plot.h"
#include "engine/image/png_io.h"
#include "runtime/app/args.h"
#include "runtime/eval/capture_bench.h"
#include "runtime/pipeline/record.h"
#include "runtime/rig/laser_calibration.h"
#include "runtime/rig/scpi.h"

namespace mrfs::app {

namespace fs = std::filesystem;

namespace {


// Plots hold display (sRGB-encoded) values already.
core::Status write_plot_png(const fs::path& path, const image::Image& plot) {
  return image::write_png(path, plot, image::PngEncoding::raw);
}

}  // namespace

// The lens schedule from --schedule <file>, else from --focus, --fps, --exposure-ms,
// --lens-model and the response time (--calibration <file> or --response-ms); the trigger
// phase follows the response time unless --trigger-phase-ms says otherwise.
core::Result<rig::LensSchedule> schedule_from_args(const Args& a) {
  if (a.has("--schedule")) {
    auto text = core::read_text_file(a.options.at("--schedule"));
    if (!text) return text.error();
    return rig::schedule_from_json(text.value(), a.options.at("--schedule"));
  }
  rig::LensSchedule s;
  s.focus_D = {3.0, 1.75, 0.5};
  if (a.has("--focus")) {
    s.focus_D.clear();
    if (!parse_list(a.options.at("--focus"), s.focus_D))
      return core::make_error("--focus: expected distances in diopters, e.g. 3,1.75,0.5");
  }
  if (!parse_option(a, "--fps", s.frame_rate_hz)) return core::make_error("--fps: expected a rate");
  if (!parse_option(a, "--exposure-ms", s.exposure_ms))
    return core::make_error("--exposure-ms: expected milliseconds");
  if (!parse_option(a, "--response-ms", s.lens.response_ms))
    return core::make_error("--response-ms: expected milliseconds");
  if (a.has("--calibration")) {
    auto t = rig::read_calibration_response_ms(a.options.at("--calibration"));
    if (!t) return t.error();
    s.lens.response_ms = t.value();
  }
  if (a.has("--lens-model")) {
    const std::string m = a.options.at("--lens-model");
    if (m == "delay")
      s.lens.model = rig::LensResponseModel::delay;
    else if (m == "first_order")
      s.lens.model = rig::LensResponseModel::first_order;
    else if (m == "second_order")
      s.lens.model = rig::LensResponseModel::second_order;
    else
      return core::make_error("--lens-model: '" + m +
                              "' is not delay, first_order or second_order");
  }
  s.trigger_phase_ms = s.lens.response_ms;
  if (!parse_option(a, "--trigger-phase-ms", s.trigger_phase_ms))
    return core::make_error("--trigger-phase-ms: expected milliseconds");
  if (auto v = rig::validate(s); !v) return v.error();
  return s;
}

int cmd_record(const Args& a) {
  if (!a.has("--source") || !a.has("--out") || !a.has("--frames"))
    return fail("usage: mrfs record --source <aravis:ID|synthetic:SCENE> --frames N --out <dir>");
  pipeline::RecordOptions o;
  o.source = a.options.at("--source");
  o.out = a.options.at("--out");
  if (!parse_count(a, "--frames", o.frames)) return fail("--frames: expected a count");
  auto schedule = schedule_from_args(a);
  if (!schedule) return fail(schedule.error().message);
  o.schedule = schedule.value();
  if (a.has("--size") && !parse_size(a.options.at("--size"), o.width, o.height))
    return fail("--size: expected WxH");
  if (!parse_count(a, "--accum-grid", o.accum_grid)) return fail("--accum-grid: expected a count");
  if (!parse_count(a, "--exposure-samples", o.exposure_samples))
    return fail("--exposure-samples: expected a count");
  o.ground_truth = !a.flags.count("--no-ground-truth");
  if (a.has("--pixel-format")) {
    auto f = rig::parse_pixel_format(a.options.at("--pixel-format"));
    if (!f) return fail("--pixel-format: " + f.error().message);
    o.camera.pixel_format = f.value();
  }
  if (!parse_option(a, "--gain-db", o.camera.gain_db)) return fail("--gain-db: expected dB");
  if (a.has("--trigger")) {
    const std::string t = a.options.at("--trigger");
    o.camera.trigger = t == "free" ? rig::TriggerMode::free_run : rig::TriggerMode::hardware;
    if (t != "free") o.camera.trigger_line = t;
  }
  if (a.has("--size")) {
    o.camera.width = o.width;
    o.camera.height = o.height;
  }
  auto r = pipeline::record(o);
  if (!r) return fail(r.error().message);
  const auto& s = r.value().statistics;
  std::printf("recorded %d frames from %s into %s\n", r.value().frames, r.value().source.c_str(),
              o.out.string().c_str());
  if (r.value().ground_truth_stacks > 0)
    std::printf("ground truth: %d stacks in %s\n", r.value().ground_truth_stacks,
                (o.out / "ground_truth").string().c_str());
  std::printf(
      "stream: %llu completed, %llu failed, %llu timed out, %llu dropped, %llu missing "
      "packets, %llu reconnects\n",
      (unsigned long long)s.completed, (unsigned long long)s.failed,
      (unsigned long long)s.timed_out, (unsigned long long)s.dropped,
      (unsigned long long)s.missing_packets, (unsigned long long)s.reconnects);
  std::printf("disk: %llu frames dropped writing (at most %zu of %zu queued)\n",
              (unsigned long long)r.value().dropped_writing, r.value().deepest_queue,
              o.queue_frames);
  return 0;
}

int cmd_calibrate_lens(const Args& a) {
  const bool simulate = a.flags.count("--simulate") > 0;
  if (simulate == a.has("--images"))
    return fail(
        "usage: mrfs calibrate lens (--images <dir> | --simulate --response-ms <t>) "
        "[--out <calibration.json>]");
  std::vector<rig::LaserImage> images;
  if (simulate) {
    double response = 4.0, noise = 0.02, from = 0, to = 9, step = 0.25;
    if (!a.has("--response-ms") || !parse_option(a, "--response-ms", response) || response < 0 ||
        response > 20)
      return fail("--simulate needs --response-ms <t> with t in [0, 20] ms");
    if (!parse_option(a, "--noise", noise) || noise < 0) return fail("--noise: expected >= 0");
    if (a.has("--phases") &&
        std::sscanf(a.options.at("--phases").c_str(), "%lf:%lf:%lf", &from, &to, &step) != 3)
      return fail("--phases: expected from:to:step in ms, e.g. 0:9:0.25");
    if (!(step > 0) || !(to > from) || (to - from) / step > 2000)
      return fail("--phases: needs from < to and a positive step (at most 2000 phases)");
    rig::LaserSimulation sim;
    sim.schedule = rig::calibration_schedule(response);
    if (to >= sim.schedule.period_ms()) return fail("--phases: must stay below the frame period");
    sim.noise_sigma = noise;
    std::vector<double> phases;
    for (double t = from; t <= to + 1e-9; t += step) phases.push_back(t);
    images = rig::simulate_laser_images(sim, phases);
    if (a.has("--save-images")) {
      const fs::path dir = a.options.at("--save-images");
      std::error_code ec;
      fs::create_directories(dir, ec);
      for (const auto& li : images)
        if (auto s = image::write_png(dir / li.name, li.image, image::PngEncoding::raw); !s)
          return fail(s.error().message);
      std::printf("wrote %zu laser images into %s\n", images.size(), dir.string().c_str());
    }
  } else {
    auto loaded = rig::load_laser_images(a.options.at("--images"));
    if (!loaded) return fail(loaded.error().message);
    images = std::move(loaded.value());
  }
  auto cal = rig::calibrate_response_time(images);
  if (!cal) return fail(cal.error().message);
  const fs::path out = a.has("--out") ? fs::path(a.options.at("--out"))
                       : simulate     ? fs::path("lens_calibration.json")
                                  : fs::path(a.options.at("--images")) / "lens_calibration.json";
  if (out.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(out.parent_path(), ec);
  }
  if (auto s = core::write_text_file_atomically(out, rig::calibration_to_json(cal.value())); !s)
    return fail(s.error().message);
  fs::path plot = out;
  plot.replace_extension(".png");
  if (auto s = write_plot_png(plot, rig::plot_calibration(cal.value())); !s)
    return fail(s.error().message);
  std::printf("response time: %.3f ms\n", cal.value().response_ms);
  std::printf("shortest line: %.2f px over %zu phases\nwrote %s\nwrote %s\n",
              cal.value().min_length_px, cal.value().sweep.size(), out.string().c_str(),
              plot.string().c_str());
  return 0;
}

int cmd_signal(const Args& a) {
  if (!a.has("--out")) return fail("usage: mrfs signal --out <dir> [--focus D1,D2,...] ...");
  auto schedule = schedule_from_args(a);
  if (!schedule) return fail(schedule.error().message);
  double rate = 100000, duration = 0, full_scale = 5;
  if (!parse_option(a, "--rate", rate) || !(rate > 0)) return fail("--rate: expected samples/s");
  duration = double(schedule.value().stack_size() * 2) / schedule.value().frame_rate_hz;
  if (!parse_option(a, "--duration", duration) || !(duration > 0))
    return fail("--duration: expected seconds");
  if (!parse_option(a, "--full-scale-V", full_scale) || !(full_scale > 0))
    return fail("--full-scale-V: expected volts");
  auto signal = rig::sample_signal(schedule.value(), rate, duration);
  if (!signal) return fail(signal.error().message);
  const fs::path dir = a.options.at("--out");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return fail(dir.string() + ": cannot create: " + ec.message());
  if (auto s = core::write_text_file_atomically(dir / "schedule.json",
                                                rig::schedule_to_json(schedule.value()));
      !s)
    return fail(s.error().message);
  if (auto s = rig::write_signal_csv(dir / "signal.csv", signal.value()); !s)
    return fail(s.error().message);
  if (auto s = rig::write_signal_binary(dir / "drive.bin", dir / "trigger.bin", signal.value(),
                                        full_scale);
      !s)
    return fail(s.error().message);
  // Fig. 4b: the drive, the lens response and the trigger over the first stack.
  const auto& sig = signal.value();
  const double shown_s = std::min(
      duration, double(schedule.value().stack_size() + 1) / schedule.value().frame_rate_hz);
  image::PlotSeries drive{"drive s(t)", {}, {}, {0.1f, 0.3f, 0.8f}};
  image::PlotSeries lens{"lens response", {}, {}, {0.85f, 0.2f, 0.1f}, true};
  image::PlotSeries trigger{"trigger (high = exposing)", {}, {}, {0.9f, 0.7f, 0.1f}};
  double top = 0;
  for (double d : sig.drive_D) top = std::max(top, d);
  const size_t stride = std::max<size_t>(1, size_t(rate / 20000));
  for (size_t i = 0; i < sig.t_s.size() && sig.t_s[i] <= shown_s; i += stride) {
    const double ms = sig.t_s[i] * 1e3;
    drive.x.push_back(ms);
    drive.y.push_back(sig.drive_D[i]);
    lens.x.push_back(ms);
    lens.y.push_back(sig.lens_D[i]);
    trigger.x.push_back(ms);
    trigger.y.push_back(sig.trigger[i] ? top * 1.05 : 0.0);
  }
  image::PlotOptions po;
  po.title = "Lens drive and camera trigger";
  po.x_label = "time (ms)";
  po.y_label = "focus (D)";
  po.width_px = 900;
  const image::PlotSeries series[] = {drive, lens, trigger};
  if (auto s = write_plot_png(dir / "signal.png", image::plot_lines(series, po)); !s)
    return fail(s.error().message);
  std::printf("signal: %zu samples at %.0f Hz (%.3f s), %zu focal images, %.2f ms transitions\n",
              sig.t_s.size(), rate, duration, schedule.value().stack_size(),
              schedule.value().transition_ms());
  for (const char* f : {"schedule.json", "signal.csv", "drive.bin", "trigger.bin", "signal.png"})
    std::printf("wrote %s\n", (dir / f).string().c_str());
  if (a.has("--upload")) {
    const std::string target = a.options.at("--upload");
    const size_t colon = target.rfind(':');
    rig::ScpiTarget t;
    t.host = target.substr(0, colon);
    double port = 5025;
    if (colon != std::string::npos &&
        (!parse_number(target.substr(colon + 1), port) || port < 1 || port > 65535))
      return fail("--upload: expected host[:port]");
    t.port = int(port);
    auto r = rig::upload_waveform(t, sig, full_scale);
    if (!r) return fail(r.error().message);
    std::printf("uploaded %zu samples per channel to %s (%s)\n", r.value().samples, target.c_str(),
                r.value().instrument.c_str());
  }
  return 0;
}

int cmd_bench_capture(const Args& a) {
  eval::CaptureBenchOptions o;
  if (a.has("--json")) o.json = a.options.at("--json");
  if (a.has("--size") && !parse_size(a.options.at("--size"), o.width, o.height))
    return fail("--size: expected WxH");
  if (!parse_option(a, "--fps", o.fps) || !(o.fps > 0) || o.fps > 1000)
    return fail("--fps: expected a rate");
  if (!parse_count(a, "--frames", o.frames)) return fail("--frames: expected a count");
  auto text = eval::bench_capture(o);
  if (!text) return fail(text.error().message);
  std::fputs(text.value().c_str(), stdout);
  return 0;
}

}  // namespace mrfs::app
