#include "runtime/eval/capture_bench.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/image/exr_io.h"
#include "runtime/eval/report_support.h"
#include "runtime/rig/aravis_camera.h"
#include "runtime/rig/fake_gige_camera.h"
#include "runtime/rig/recorder.h"

namespace mrfs::eval {

namespace fs = std::filesystem;
using core::make_error;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct StorageTimes {
  double write_fps = 0, read_fps = 0;
  uintmax_t bytes_per_frame = 0;
};

// Writes `runs` copies of `frame` as a recording does (flat out, as the disk thread does) and
// reads them back: frames per second each way, and the bytes of a frame. `as_before` stores
// them as captures were stored before their bit depth was kept: R, G, B as 32-bit floats.
core::Result<StorageTimes> time_storage(const rig::Frame& frame, bool as_before, int runs) {
  const fs::path dir = fs::temp_directory_path() /
                       ("mrfs-bench-capture-" + std::to_string(getpid()) +
                        (as_before ? "-float" : "-codes"));
  std::error_code ec;
  fs::remove_all(dir, ec);
  auto recorder = rig::CaptureRecorder::create(dir, rig::Capture{});
  if (!recorder) return recorder.error();
  rig::Frame f = frame;
  auto t0 = Clock::now();
  for (int i = 0; i < runs; ++i) {
    f.sequence = uint64_t(i);
    f.device_time_ns = int64_t(i) * 33'333'333;
    const fs::path old_style = dir / ("float_" + std::to_string(i) + ".exr");
    if (auto s = as_before ? image::write_exr(old_style, f.image) : recorder.value().append(f); !s)
      return s.error();
  }
  StorageTimes t;
  t.write_fps = runs / (ms_since(t0) * 1e-3);
  const rig::Capture& c = recorder.value().capture();
  t.bytes_per_frame = fs::file_size(as_before ? dir / "float_0.exr" : dir / c.frames[0].file, ec);
  t0 = Clock::now();
  for (int i = 0; i < runs; ++i) {
    if (as_before) {
      if (auto back = image::read_exr(dir / ("float_" + std::to_string(i) + ".exr")); !back)
        return back.error();
    } else if (auto back = rig::read_capture_frame(c, size_t(i)); !back) {
      return back.error();
    }
  }
  t.read_fps = runs / (ms_since(t0) * 1e-3);
  fs::remove_all(dir, ec);
  return t;
}

nlohmann::ordered_json storage_json(const StorageTimes& t, double need_fps) {
  return {{"bytes_per_frame", t.bytes_per_frame},
          {"write_fps", round_to(t.write_fps, 1)},
          {"read_fps", round_to(t.read_fps, 1)},
          {"write_x_realtime", round_to(t.write_fps / need_fps, 2)}};
}

// The fake camera's picture: a moving ramp with sensor-like noise of a few codes, so that the
// stored frames compress as a real camera's do, not as a clean ramp would.
uint8_t noisy_ramp(uint64_t id, int x, int y) {
  uint32_t h = uint32_t(x) * 73856093u ^ uint32_t(y) * 19349663u ^ uint32_t(id) * 83492791u;
  h = (h ^ (h >> 13)) * 0x5bd1e995u;
  const int noise = int((h >> 16) % 7) - 3;
  return uint8_t(std::clamp(int((x / 4 + y / 3 + id) & 0xbf) + 32 + noise, 0, 255));
}

}  // namespace

core::Result<std::string> bench_capture(const CaptureBenchOptions& o) {
  auto fake = rig::FakeGigECamera::start("BENCH01", [](uint64_t id, int w, int h, uint8_t* px) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) px[size_t(y) * w + x] = noisy_ramp(id, x, y);
  });
  if (!fake) return fake.error();
  rig::AravisOptions ao;
  ao.device_id = fake.value()->device_id();
  auto camera = rig::AravisCamera::open(ao);
  if (!camera) return camera.error();
  rig::CaptureConfig config;
  config.width = o.width;
  config.height = o.height;
  config.frame_rate_hz = o.fps;
  config.exposure_ms = std::min(10.0, 500.0 / o.fps);
  if (auto s = camera.value()->configure(config); !s) return s.error();
  if (camera.value()->width() != o.width || camera.value()->height() != o.height)
    return make_error("bench capture: the fake camera gave " +
                      std::to_string(camera.value()->width()) + "x" +
                      std::to_string(camera.value()->height()));
  // The stream is recorded as mrfs record does: through the bounded queue to a disk thread.
  const fs::path recording = fs::temp_directory_path() /
                             ("mrfs-bench-recording-" + std::to_string(getpid()));
  std::error_code ec;
  fs::remove_all(recording, ec);
  auto recorder = rig::CaptureRecorder::create(recording, rig::Capture{});
  if (!recorder) return recorder.error();
  rig::RecordingQueue queue(recorder.value(), o.queue_frames);
  if (auto s = camera.value()->start(); !s) return s.error();
  std::vector<int64_t> host_ns;
  int incomplete = 0;
  rig::Frame last;
  const auto deadline =
      Clock::now() + std::chrono::milliseconds(int64_t(1000.0 * o.frames / o.fps * 3 + 5000));
  while (int(host_ns.size()) < o.frames && Clock::now() < deadline) {
    auto f = camera.value()->next_frame(std::chrono::milliseconds(200));
    if (!f) return f.error();
    if (!f.value()) continue;
    if (f.value()->status != rig::FrameStatus::complete) {
      ++incomplete;
      continue;
    }
    host_ns.push_back(f.value()->host_time_ns);
    last = *f.value();
    queue.push(std::move(*f.value()));
    if (host_ns.size() % 30 == 0)
      core::log_info("bench capture: " + std::to_string(host_ns.size()) + "/" +
                     std::to_string(o.frames) + " frames");
  }
  camera.value()->stop();
  const core::Status recorded = queue.finish();
  fs::remove_all(recording, ec);
  if (!recorded) return recorded.error();
  const rig::StreamStatistics stats = camera.value()->statistics();
  if (host_ns.size() < 2) return make_error("bench capture: fewer than two frames arrived");
  const double span_s = double(host_ns.back() - host_ns.front()) * 1e-9;
  const double fps = double(host_ns.size() - 1) / span_s;
  core::log_info("bench capture: storing frames as float and as 8-bit codes");
  const int runs = std::max(1, o.exr_runs);
  auto as_float = time_storage(last, true, runs);
  if (!as_float) return as_float.error();
  auto as_codes = time_storage(last, false, runs);
  if (!as_codes) return as_codes.error();
  nlohmann::ordered_json doc = {
      {"bench", "capture"},
      {"camera",
       "Aravis fake GigE Vision camera, in-process on 127.0.0.1 (GVCP/GVSP over loopback)"},
      {"width", o.width},
      {"height", o.height},
      {"pixel_format", "Mono8"},
      {"requested_fps", o.fps},
      {"frames", host_ns.size()},
      {"fps", round_to(fps, 2)},
      {"dropped", stats.lost()},
      {"incomplete", incomplete},
      {"missing_packets", stats.missing_packets},
      {"recording",
       {{"frames_written", queue.written()},
        {"dropped_writing", queue.dropped()},
        {"deepest_queue", queue.deepest()},
        {"queue_frames", o.queue_frames}}},
      {"storage",
       {{"frames", runs},
        {"realtime_fps", o.fps},
        {"before_float32_rgb", storage_json(as_float.value(), o.fps)},
        {"now_" + std::to_string(last.samples.bits) + "bit_codes",
         storage_json(as_codes.value(), o.fps)}}}};
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  return text;
}

}  // namespace mrfs::eval
