#include "runtime/pipeline/capture_sources.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "runtime/rig/aravis_camera.h"
#include "runtime/rig/capture_folder.h"
#include "runtime/rig/playback_source.h"

namespace mrfs::pipeline {
namespace fs = std::filesystem;
using core::make_error;
using json = nlohmann::ordered_json;

core::Result<SourceSpec> parse_source_spec(const std::string& text) {
  const size_t colon = text.find(':');
  SourceSpec spec;
  spec.text = text;
  spec.kind = text.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : text.substr(colon + 1);
  const std::string forms = "aravis:ID[,ID2], playback:DIR or synthetic:SCENE";
  if (spec.kind != "aravis" && spec.kind != "playback" && spec.kind != "synthetic")
    return make_error("--source: '" + text + "' is not " + forms);
  if (rest.empty()) return make_error("--source: '" + text + "' names no target (" + forms + ")");
  if (spec.kind == "aravis") {
    size_t start = 0;
    while (start <= rest.size()) {
      const size_t comma = rest.find(',', start);
      spec.targets.push_back(rest.substr(start, comma - start));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    for (const auto& t : spec.targets)
      if (t.empty()) return make_error("--source: '" + text + "' has an empty camera id");
    if (spec.targets.size() > 2)
      return make_error("--source: '" + text + "': at most two cameras (one per eye)");
  } else {
    spec.targets = {rest};
  }
  return spec;
}

core::Result<rig::LensSchedule> capture_schedule(const fs::path& folder) {
  auto capture = rig::load_capture(folder);
  if (!capture) return capture.error();
  const rig::Capture& c = capture.value();
  if (!c.schedule_json.empty())
    return rig::schedule_from_json(c.schedule_json, (folder / "capture.json").string());
  rig::LensSchedule schedule;
  schedule.order = rig::SweepOrder::sawtooth;
  schedule.focus_D.clear();
  for (const rig::CaptureFrame& f : c.frames) {
    bool seen = false;
    for (double d : schedule.focus_D) seen = seen || std::abs(d - f.focus_D) < 1e-6;
    if (seen) break;  // the second sweep begins
    schedule.focus_D.push_back(f.focus_D);
  }
  if (c.frames.size() > 1) {
    const double span_s = (c.frames.back().timestamp_ns - c.frames.front().timestamp_ns) * 1e-9;
    if (span_s > 0) schedule.frame_rate_hz = double(c.frames.size() - 1) / span_s;
  }
  // The recording's exposure must fit in its frame period for the schedule to validate.
  schedule.exposure_ms = std::min(c.frames.front().exposure_ms, 0.9 * schedule.period_ms());
  schedule.trigger_phase_ms = 0;
  if (auto s = rig::validate(schedule); !s)
    return make_error(folder.string() + ": no usable lens schedule: " + s.error().message);
  return schedule;
}

namespace {
core::Result<OpenedSource> open_synthetic(const std::string& scene, const SourceOptions& o) {
  OpenedSource out;
  auto ctx = gpu::Context::create(gpu::ContextOptions::from_environment());
  if (!ctx) return ctx.error();
  out.own_context = std::move(ctx.value());
  rig::SyntheticOptions so;
  so.schedule = o.schedule;
  so.width = o.width;
  so.height = o.height;
  so.accum_grid = o.accum_grid;
  so.exposure_samples = o.exposure_samples;
  so.ground_truth = o.ground_truth;
  auto s = rig::SyntheticCapture::create(*out.own_context, scene, so);
  if (!s) return s.error();
  out.synthetic = s.value().get();
  out.info_json =
      json{{"scene", scene},
           {"renderer", out.synthetic->renderer_description()},
           {"focus", "the lens response model's mean focal power over each exposure"},
           {"ground_truth", o.ground_truth ? "each stack at the middle of its last exposure, "
                                             "at the schedule's focus distances"
                                           : "none"}}
          .dump();
  out.schedule = o.schedule;
  out.source = std::move(s.value());
  return out;
}

core::Result<OpenedSource> open_aravis(const std::string& id, const SourceOptions& o) {
  rig::AravisOptions ao;
  ao.device_id = id;
  ao.schedule = o.schedule;
  auto cam = rig::AravisCamera::open(ao);
  if (!cam) return cam.error();
  rig::CaptureConfig config = o.camera;
  config.exposure_ms = o.schedule.exposure_ms;
  config.frame_rate_hz = o.schedule.frame_rate_hz;
  if (auto s = cam.value()->configure(config); !s) return s.error();
  OpenedSource out;
  out.info_json =
      json{{"device", cam.value()->describe()},
           {"pixel_format", rig::pixel_format_name(config.pixel_format)},
           {"trigger", config.trigger == rig::TriggerMode::hardware ? config.trigger_line
                                                                     : "free run"},
           {"gain_db", config.gain_db}}
          .dump();
  out.schedule = o.schedule;
  out.source = std::move(cam.value());
  return out;
}

core::Result<OpenedSource> open_playback(const fs::path& folder, const SourceOptions& o) {
  auto schedule = capture_schedule(folder);
  if (!schedule) return schedule.error();
  rig::PlaybackOptions po;
  po.loop = o.loop;
  po.realtime = o.realtime;
  auto p = rig::PlaybackSource::open(folder, po);
  if (!p) return p.error();
  OpenedSource out;
  out.info_json = json{{"folder", folder.string()},
                       {"frames", p.value()->capture().frames.size()},
                       {"loop", o.loop},
                       {"realtime", o.realtime}}
                      .dump();
  out.schedule = schedule.value();
  out.source = std::move(p.value());
  return out;
}
}  // namespace

core::Result<OpenedSource> open_source(const SourceSpec& spec, size_t index,
                                       const SourceOptions& options) {
  if (index >= spec.targets.size())
    return make_error("--source: '" + spec.text + "' has no source " + std::to_string(index + 1));
  if (spec.kind != "playback")
    if (auto v = rig::validate(options.schedule); !v) return v.error();
  const std::string& target = spec.targets[index];
  if (spec.kind == "synthetic") return open_synthetic(target, options);
  if (spec.kind == "aravis") return open_aravis(target, options);
  return open_playback(target, options);
}

}  // namespace mrfs::pipeline
