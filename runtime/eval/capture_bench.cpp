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

namespace mrfs::eval {

namespace fs = std::filesystem;
using core::make_error;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct ExrTimes {
  double write_ms = 0, read_ms = 0;
  uintmax_t bytes = 0;
};

core::Result<ExrTimes> time_exr(const image::Image& frame, int runs) {
  const fs::path dir =
      fs::temp_directory_path() / ("mrfs-bench-capture-" + std::to_string(getpid()));
  std::error_code ec;
  fs::create_directories(dir, ec);
  std::vector<double> writes, reads;
  ExrTimes t;
  for (int i = 0; i < runs; ++i) {
    const fs::path path = dir / "frame.exr";
    auto t0 = Clock::now();
    if (auto s = image::write_exr(path, frame); !s) return s.error();
    writes.push_back(ms_since(t0));
    t.bytes = fs::file_size(path, ec);
    t0 = Clock::now();
    auto back = image::read_exr(path);
    if (!back) return back.error();
    reads.push_back(ms_since(t0));
  }
  fs::remove_all(dir, ec);
  t.write_ms = median(writes);
  t.read_ms = median(reads);
  return t;
}

}  // namespace

core::Result<std::string> bench_capture(const CaptureBenchOptions& o) {
  auto fake = rig::FakeGigECamera::start("BENCH01", [](uint64_t id, int w, int h, uint8_t* px) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) px[size_t(y) * w + x] = uint8_t((x + y + id) & 0xff);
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
  if (auto s = camera.value()->start(); !s) return s.error();
  std::vector<int64_t> host_ns;
  int incomplete = 0;
  image::Image last;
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
    last = std::move(f.value()->image);
    if (host_ns.size() % 30 == 0)
      core::log_info("bench capture: " + std::to_string(host_ns.size()) + "/" +
                     std::to_string(o.frames) + " frames");
  }
  camera.value()->stop();
  const rig::StreamStatistics stats = camera.value()->statistics();
  if (host_ns.size() < 2) return make_error("bench capture: fewer than two frames arrived");
  const double span_s = double(host_ns.back() - host_ns.front()) * 1e-9;
  const double fps = double(host_ns.size() - 1) / span_s;
  auto exr = time_exr(last, std::max(1, o.exr_runs));
  if (!exr) return exr.error();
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
      {"exr_frame",
       {{"channels", last.channels},
        {"bytes", exr.value().bytes},
        {"write_ms", round_to(exr.value().write_ms, 2)},
        {"read_ms", round_to(exr.value().read_ms, 2)},
        {"runs", std::max(1, o.exr_runs)}}}};
  const std::string text = doc.dump(2) + "\n";
  if (!o.json.empty())
    if (auto s = core::write_text_file_atomically(o.json, text); !s) return s.error();
  return text;
}

}  // namespace mrfs::eval
