// `mrfs run`: the headset's live loop. Capture sources run on their own threads (one per
// camera, runtime/pipeline/capture_thread.h); the loop takes the newest complete stack of each,
// drives the frame pipeline for both eyes (motion, gaze, render + mix, decomposition), presents
// the panels to the sink, and measures every stage. It ends after --frames or --duration, at
// the end of a recording that does not loop, or when `stop` is set (SIGINT/SIGTERM): the frame
// in progress finishes and the sink and run.json are complete.
//
// run.json: {"frames", "dropped", "fps", "device", "size", "stages": {"<stage>": {"ms_p50",
// "ms_p95", "gpu_ms_p50", "gpu_ms_p95"}}, "latency_ms": {"p50", "p95"}, ...}; stage times are
// per eye and frame except `capture` (per stack, on the capture thread).
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/platform/window.h"
#include "runtime/motion/compensator.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::pipeline {

struct RunOptions {
  std::filesystem::path scene;  // a .mrscene, or a bundle folder (its manifest.json)
  std::string source;           // empty: the scene's CaptureBackground, looping playback
  std::string gaze;             // empty: the layout's own volume centre
  // The display's focus-tunable lens, commanded with the volume centre when it moves:
  // empty (none), sim (a simulated lens) or optotune:PORT.
  std::string display_lens;
  // files[:DIR] | null | window | window:headset[:M0,M1,...] (display/window_sink.h)
  std::string sink = "files";
  std::filesystem::path out;    // files sink folder (files:DIR sets it); run.json goes there too
  std::filesystem::path stats;  // run.json elsewhere
  int frames = 0;               // frames to show (0: until --duration, the end, or a signal)
  double duration_s = 0;
  int width_px = 0, height_px = 0;         // 0: by the device (preview on a software device)
  std::optional<motion::FlowMethod> motion;  // unset: by the device and the source
  bool realtime = true;                      // playback at the pace of its timestamps
  rig::LensSchedule schedule;                // aravis and synthetic sources
  int accum_grid = 3;                        // synthetic source: views per side
  std::filesystem::path watch;  // a deploy target: its `current` bundle is swapped in live
  int watch_interval_ms = 200;  // how often `current` is looked at (0: before every frame)
  const std::atomic<bool>* stop = nullptr;  // set to end the run after the current frame
  bool status_line = true;                  // the live status line on stderr
  // false: capture on the loop's own thread, one stage after another (the serial baseline)
  bool pipelined = true;
  // Called on the loop's thread after each frame is shown (both eyes), with the frames shown.
  std::function<void(int shown)> on_frame;
  // Window sinks open their windows here; ctx must have been made with its extensions.
  platform::Windowing* windowing = nullptr;
};

// Whether a --sink spec shows windows (and so needs platform::Windowing before the context).
bool sink_shows_windows(const std::string& sink);

struct RunResult {
  int frames = 0;
  uint64_t dropped = 0;
  double fps = 0;
  std::filesystem::path stats;  // run.json
  std::string stats_json;
  int scene_swaps = 0;  // bundles swapped in by --watch
};

// The processing size the loop picks on this device: the paper's 1024x602 on a GPU, a quarter
// of that on a software rasterizer (lavapipe).
struct DeviceDefaults {
  bool software = false;
  int width_px = 1024, height_px = 602;
  motion::FlowMethod motion = motion::FlowMethod::patchmatch;
};
DeviceDefaults device_defaults(gpu::Context& ctx);

core::Result<RunResult> run(gpu::Context& ctx, const RunOptions& options);

}  // namespace mrfs::pipeline
