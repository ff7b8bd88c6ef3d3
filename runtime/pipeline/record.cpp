#include "runtime/pipeline/record.h"

#include <cstdio>

#include <nlohmann/json.hpp>

#include "engine/core/log.h"
#include "engine/image/exr_io.h"
#include "runtime/pipeline/capture_sources.h"
#include "runtime/rig/recorder.h"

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

// Writes the ground truth of the stack a synthetic frame completed (on the writer thread).
rig::RecordingQueue::AfterWrite ground_truth_writer(rig::GroundTruth truth, int& truth_stacks) {
  return [truth = std::move(truth), &truth_stacks](rig::CaptureRecorder& recorder) -> core::Status {
    char name[48];
    std::snprintf(name, sizeof name, "ground_truth/stack_%06llu.exr",
                  (unsigned long long)truth.stack);
    const fs::path path = recorder.capture().folder / name;
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
    if (auto s = image::write_exr_stack(path, truth.images); !s) return s;
    if (auto s = recorder.add_ground_truth({name, truth.first_frame, truth.timestamp_ns}); !s)
      return s;
    ++truth_stacks;
    return core::ok_status();
  };
}

// Pulls frames until `frames` complete ones are queued for the disk; incomplete ones are
// skipped and errors (a camera away) are logged until nothing came for `give_up_after`. A
// camera's frames that the full queue has no room for are dropped (and counted); a synthetic
// source waits for room instead, as it can.
core::Status pump(rig::CaptureSource& source, rig::RecordingQueue& queue, int frames,
                  std::chrono::milliseconds give_up_after, rig::SyntheticCapture* synthetic,
                  int& truth_stacks) {
  auto last_progress = std::chrono::steady_clock::now();
  int queued = 0;
  std::string last_error;
  while (queued < frames) {
    if (auto e = queue.error()) return *e;
    if (std::chrono::steady_clock::now() - last_progress > give_up_after)
      return make_error(source.describe() + ": no frame for " +
                        std::to_string(give_up_after.count()) + " ms" +
                        (last_error.empty() ? "" : "; last error: " + last_error) + " (" +
                        std::to_string(queue.written()) + " frames recorded and kept)");
    auto f = source.next_frame(std::chrono::milliseconds(200));
    if (!f) {
      if (f.error().message != last_error) core::log_warning(f.error().message);
      last_error = f.error().message;
      if (synthetic) return f.error();  // rendering errors do not go away by waiting
      continue;
    }
    if (!f.value() || f.value()->status != rig::FrameStatus::complete) continue;
    last_progress = std::chrono::steady_clock::now();
    rig::RecordingQueue::AfterWrite after;
    if (synthetic)
      if (auto truth = synthetic->take_ground_truth())
        after = ground_truth_writer(std::move(*truth), truth_stacks);
    if (!queue.push(std::move(*f.value()), std::move(after), synthetic != nullptr)) continue;
    ++queued;
    progress(queued, frames);
  }
  return core::ok_status();
}

}  // namespace

core::Result<RecordSummary> record(const RecordOptions& o) {
  if (o.frames <= 0) return make_error("record: --frames must be at least 1");
  if (auto v = rig::validate(o.schedule); !v) return v.error();
  auto spec = parse_source_spec(o.source);
  if (!spec) return spec.error();
  if (spec.value().kind == "playback" || spec.value().targets.size() != 1)
    return make_error("--source: '" + o.source +
                      "' is not aravis:<device id> or synthetic:<scene.mrscene>");
  SourceOptions so;
  so.schedule = o.schedule;
  so.camera = o.camera;
  so.width = o.width;
  so.height = o.height;
  so.accum_grid = o.accum_grid;
  so.exposure_samples = o.exposure_samples;
  so.ground_truth = o.ground_truth;
  auto opened = open_source(spec.value(), 0, so);
  if (!opened) return opened.error();
  rig::CaptureSource* source = opened.value().source.get();
  rig::SyntheticCapture* synthetic = opened.value().synthetic;
  json info = json::parse(opened.value().info_json);

  rig::Capture header;
  header.source = o.source;
  header.stack_size = o.schedule.stack_size();
  header.schedule_json = rig::schedule_to_json(o.schedule);
  header.source_info_json = info.dump();
  auto recorder = rig::CaptureRecorder::create(o.out, header);
  if (!recorder) return recorder.error();
  if (auto s = source->start(); !s) return s.error();
  RecordSummary summary;
  summary.source = source->describe();
  rig::RecordingQueue queue(recorder.value(), o.queue_frames);
  core::Status pumped = pump(*source, queue, o.frames, o.give_up_after, synthetic,
                             summary.ground_truth_stacks);
  source->stop();
  const core::Status written = queue.finish();
  if (pumped && !written) pumped = written;
  summary.statistics = source->statistics();
  summary.dropped_writing = queue.dropped();
  summary.deepest_queue = queue.deepest();
  summary.frames = int(recorder.value().capture().frames.size());
  if (summary.dropped_writing > 0)
    core::log_warning("record: the disk fell behind: " + std::to_string(summary.dropped_writing) +
                      " frames dropped (queue of " + std::to_string(o.queue_frames) + ")");
  // The stream's counters go into the metadata, also when the recording ended early.
  if (summary.frames > 0) {
    rig::Capture final_capture = recorder.value().capture();
    info["statistics"] = statistics_json(summary.statistics);
    info["statistics"]["dropped_writing"] = summary.dropped_writing;
    final_capture.source_info_json = info.dump();
    if (auto s = rig::write_capture_metadata(final_capture); !s) return s.error();
  }
  if (!pumped) return pumped.error();
  if (const gpu::Context* c = opened.value().own_context.get(); c && c->validation_error_count())
    return make_error("record: Vulkan validation reported errors while rendering the frames");
  return summary;
}

}  // namespace mrfs::pipeline
