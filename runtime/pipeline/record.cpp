#include "runtime/pipeline/record.h"

#include <cstdio>

#include <nlohmann/json.hpp>

#include "engine/core/log.h"
#include "engine/image/exr_io.h"
#include "runtime/rig/aravis_camera.h"
#include "runtime/rig/recorder.h"
#include "runtime/rig/synthetic_capture.h"

namespace mrfs::pipeline {

namespace fs = std::filesystem;
using core::make_error;
using json = nlohmann::ordered_json;

namespace {

json statistics_json(const rig::StreamStatistics& s) {
  return {{"completed", s.completed},
          {"failed", s.failed},
          {"timed_out", s.timed_out},
          {"dropped", s.dropped},
          {"missing_packets", s.missing_packets},
          {"resent_packets", s.resent_packets},
          {"reconnects", s.reconnects}};
}

void progress(int done, int total) {
  if (done == total || done % 10 == 0 || done == 1)
    core::log_info("record: frame " + std::to_string(done) + "/" + std::to_string(total));
}

// Pulls frames until `frames` complete ones are recorded; incomplete ones are skipped and
// errors (a camera away) are logged until nothing came for `give_up_after`.
core::Status pump(rig::CaptureSource& source, rig::CaptureRecorder& recorder, int frames,
                  std::chrono::milliseconds give_up_after, rig::SyntheticCapture* synthetic,
                  int& truth_stacks) {
  auto last_progress = std::chrono::steady_clock::now();
  int recorded = 0;
  std::string last_error;
  while (recorded < frames) {
    if (std::chrono::steady_clock::now() - last_progress > give_up_after)
      return make_error(source.describe() + ": no frame for " +
                        std::to_string(give_up_after.count()) + " ms" +
                        (last_error.empty() ? "" : "; last error: " + last_error) + " (" +
                        std::to_string(recorded) + " frames recorded and kept)");
    auto f = source.next_frame(std::chrono::milliseconds(200));
    if (!f) {
      if (f.error().message != last_error) core::log_warning(f.error().message);
      last_error = f.error().message;
      if (synthetic) return f.error();  // rendering errors do not go away by waiting
      continue;
    }
    if (!f.value() || f.value()->status != rig::FrameStatus::complete) continue;
    if (auto s = recorder.append(*f.value()); !s) return s;
    ++recorded;
    last_progress = std::chrono::steady_clock::now();
    progress(recorded, frames);
    if (synthetic)
      if (auto truth = synthetic->take_ground_truth()) {
        char name[48];
        std::snprintf(name, sizeof name, "ground_truth/stack_%06llu.exr",
                      (unsigned long long)truth->stack);
        const fs::path path = recorder.capture().folder / name;
        std::error_code ec;
        fs::create_directories(path.parent_path(), ec);
        if (auto s = image::write_exr_stack(path, truth->images); !s) return s;
        if (auto s = recorder.add_ground_truth({name, truth->first_frame, truth->timestamp_ns}); !s)
          return s;
        ++truth_stacks;
      }
  }
  return core::ok_status();
}

}  // namespace

core::Result<RecordSummary> record(const RecordOptions& o, gpu::Context* ctx) {
  if (o.frames <= 0) return make_error("record: --frames must be at least 1");
  if (auto v = rig::validate(o.schedule); !v) return v.error();
  const size_t colon = o.source.find(':');
  const std::string kind = o.source.substr(0, colon);
  const std::string target = colon == std::string::npos ? "" : o.source.substr(colon + 1);
  if ((kind != "aravis" && kind != "synthetic") || colon == std::string::npos)
    return make_error("--source: '" + o.source +
                      "' is not aravis:<device id> or synthetic:<scene.mrscene>");

  rig::Capture header;
  header.source = o.source;
  header.stack_size = o.schedule.stack_size();
  header.schedule_json = rig::schedule_to_json(o.schedule);
  std::unique_ptr<rig::CaptureSource> source;
  rig::SyntheticCapture* synthetic = nullptr;
  json info;
  if (kind == "synthetic") {
    if (!ctx) return make_error("record: a synthetic source needs a GPU context");
    rig::SyntheticOptions so;
    so.schedule = o.schedule;
    so.width = o.width;
    so.height = o.height;
    so.accum_grid = o.accum_grid;
    so.exposure_samples = o.exposure_samples;
    so.ground_truth = o.ground_truth;
    auto s = rig::SyntheticCapture::create(*ctx, target, so);
    if (!s) return s.error();
    synthetic = s.value().get();
    info = {{"scene", target},
            {"renderer", synthetic->renderer_description()},
            {"focus", "the lens response model's mean focal power over each exposure"},
            {"ground_truth", o.ground_truth ? "each stack at the middle of its last exposure, "
                                              "at the schedule's focus distances"
                                            : "none"}};
    source = std::move(s.value());
  } else {
    rig::AravisOptions ao;
    ao.device_id = target;
    ao.schedule = o.schedule;
    auto cam = rig::AravisCamera::open(ao);
    if (!cam) return cam.error();
    rig::CaptureConfig config = o.camera;
    config.exposure_ms = o.schedule.exposure_ms;
    config.frame_rate_hz = o.schedule.frame_rate_hz;
    if (auto s = cam.value()->configure(config); !s) return s.error();
    info = {{"device", cam.value()->describe()},
            {"pixel_format", rig::pixel_format_name(config.pixel_format)},
            {"trigger",
             config.trigger == rig::TriggerMode::hardware ? config.trigger_line : "free run"},
            {"gain_db", config.gain_db}};
    source = std::move(cam.value());
  }
  header.source_info_json = info.dump();
  auto recorder = rig::CaptureRecorder::create(o.out, header);
  if (!recorder) return recorder.error();
  if (auto s = source->start(); !s) return s.error();
  RecordSummary summary;
  summary.source = source->describe();
  const core::Status pumped = pump(*source, recorder.value(), o.frames, o.give_up_after, synthetic,
                                   summary.ground_truth_stacks);
  source->stop();
  summary.statistics = source->statistics();
  summary.frames = int(recorder.value().capture().frames.size());
  // The stream's counters go into the metadata, also when the recording ended early.
  if (summary.frames > 0) {
    rig::Capture final_capture = recorder.value().capture();
    info["statistics"] = statistics_json(summary.statistics);
    final_capture.source_info_json = info.dump();
    if (auto s = rig::write_capture_metadata(final_capture); !s) return s.error();
  }
  if (!pumped) return pumped.error();
  return summary;
}

}  // namespace mrfs::pipeline
