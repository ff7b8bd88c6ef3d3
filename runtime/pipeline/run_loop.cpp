#include "runtime/pipeline/run_loop.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/render/view.h"
#include "engine/scene/scene_file.h"
#include "runtime/display/file_sink.h"
#include "runtime/display/window_sink.h"
#include "runtime/rig/optotune_driver.h"
#include "runtime/rig/simulated_lens.h"
#include "runtime/display/gaze.h"
#include "runtime/pipeline/bundle.h"
#include "runtime/pipeline/capture_thread.h"
#include "runtime/pipeline/frame_pipeline.h"
#include "runtime/rig/capture_folder.h"

namespace mrfs::pipeline {
namespace fs = std::filesystem;
using core::make_error;
using json = nlohmann::ordered_json;

DeviceDefaults device_defaults(gpu::Context& ctx) {
  VkPhysicalDeviceProperties p{};
  vkGetPhysicalDeviceProperties(ctx.physical_device(), &p);
  DeviceDefaults d;
  d.software = p.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  if (d.software) {
    // A quarter of the paper's size, and OpenCV DIS flow: the motion evaluation measured it
    // about 100x faster than PatchMatch on lavapipe.
    d.width_px = 256;
    d.height_px = 150;
    d.motion = motion::FlowMethod::dis;
  }
  return d;
}

namespace {
int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double resident_mb() {
  long pages = 0, resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return double(resident) * double(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5));
  return v[i];
}

// Per-stage samples over the run.
struct StageSamples {
  std::vector<double> ms, gpu_ms;
};

struct RunScene {
  fs::path file;     // the .mrscene
  fs::path bundle;   // the bundle folder it came from; empty for a plain scene
  std::string manifest_text;
};

core::Result<RunScene> resolve_scene(const fs::path& path) {
  if (!core::is_folder(path)) return RunScene{path, {}, {}};
  // The real folder, not a deploy target's `current` link: a later deploy moves that link.
  std::error_code ec;
  const fs::path bundle = fs::canonical(path, ec);
  if (ec) return make_error(path.string() + ": " + ec.message());
  auto manifest = verify_bundle(bundle);
  if (!manifest) return manifest.error();
  return RunScene{bundle / manifest.value().scene, bundle, manifest.value().text};
}

// The scene's CaptureBackground folder as a playback source.
core::Result<std::string> default_source(scene::Scene& sc, const fs::path& scene_file) {
  std::string folder;
  sc.registry.view<scene::CaptureBackground>().each([&](core::Entity, scene::CaptureBackground& c) {
    if (folder.empty()) folder = sc.resolve(c.capture).string();
  });
  if (folder.empty())
    return make_error(scene_file.string() +
                      ": the scene has no CaptureBackground; give --source (playback:DIR, "
                      "synthetic:SCENE or aravis:ID)");
  return "playback:" + folder;
}

// Watches a deploy target's `current` bundle and swaps it into the pipeline between frames.
class BundleWatcher {
 public:
  BundleWatcher(fs::path target, std::string running_manifest, int interval_ms)
      : target_(std::move(target)), running_(std::move(running_manifest)),
        interval_ns_(int64_t(interval_ms) * 1'000'000) {}

  // Checks at most every interval; returns true when a new bundle was swapped in.
  bool poll(FramePipeline& pipeline) {
    const int64_t now = steady_ns();
    if (last_check_ns_ != 0 && now - last_check_ns_ < interval_ns_) return false;
    last_check_ns_ = now;
    const fs::path current = target_ / "current";
    auto text = core::read_text_file(current / "manifest.json");
    if (!text || text.value() == running_) return false;
    std::error_code ec;
    const fs::path release = fs::canonical(current, ec);  // stays put while it runs
    if (ec || release.string() + "\n" + text.value() == rejected_) return false;
    auto manifest = verify_bundle(release);
    auto swap = [&]() -> core::Status {
      if (!manifest) return manifest.error();
      const fs::path file = release / manifest.value().scene;
      auto sc = scene::load_scene(file);
      if (!sc) return sc.error();
      auto source = default_source(sc.value(), file);
      if (auto s = pipeline.set_scene(std::move(sc.value())); !s) return s;
      swapped_source_ = source ? source.value() : "";
      return core::ok_status();
    }();
    if (!swap) {
      core::log_warning("run --watch: " + release.string() +
                        " is not swapped in, the running scene stays: " + swap.error().message);
      rejected_ = release.string() + "\n" + text.value();  // a new deploy is tried again
      return false;
    }
    core::log_info("run --watch: swapped in " + release.string());
    if (auto s = mark_running(target_, release); !s) core::log_warning(s.error().message);
    running_ = manifest.value().text;
    ++swaps_;
    return true;
  }
  int swaps() const { return swaps_; }
  // The CaptureBackground of the scene last swapped in, as a source ("" if it has none).
  const std::string& swapped_source() const { return swapped_source_; }

 private:
  fs::path target_;
  std::string running_;   // the running bundle's manifest
  std::string rejected_;  // the last bad release (its path and manifest)
  std::string swapped_source_;
  int64_t interval_ns_;
  int64_t last_check_ns_ = 0;
  int swaps_ = 0;
};

// One capture thread per source of the spec (one camera per eye where two are given).
core::Result<std::vector<std::unique_ptr<CaptureThread>>> open_capture_threads(
    const SourceSpec& spec, const SourceOptions& options) {
  std::vector<std::unique_ptr<CaptureThread>> threads;
  for (size_t i = 0; i < spec.targets.size(); ++i) {
    auto opened = open_source(spec, i, options);
    if (!opened) return opened.error();
    // A camera, or a source played at its own pace, runs free; an unpaced one waits for the loop.
    const bool free_running = spec.kind == "aravis" || options.realtime;
    threads.push_back(std::make_unique<CaptureThread>(std::move(opened.value()), options.width,
                                                      options.height, free_running));
  }
  return threads;
}

core::Result<std::unique_ptr<rig::LensDriver>> open_display_lens(const std::string& spec) {
  if (spec == "sim")
    return std::unique_ptr<rig::LensDriver>(std::make_unique<rig::SimulatedLens>(
        rig::LensResponse{}, [] { return steady_ns() * 1e-9; }));
  if (spec.rfind("optotune:", 0) == 0 && spec.size() > 9) {
    auto lens = rig::OptotuneDriver::open(spec.substr(9));
    if (!lens) return lens.error();
    return std::unique_ptr<rig::LensDriver>(std::move(lens.value()));
  }
  return make_error("--display-lens: '" + spec + "' is not sim or optotune:PORT");
}

json stage_json(const StageSamples& s) {
  return {{"ms_p50", percentile(s.ms, 0.5)},
          {"ms_p95", percentile(s.ms, 0.95)},
          {"gpu_ms_p50", percentile(s.gpu_ms, 0.5)},
          {"gpu_ms_p95", percentile(s.gpu_ms, 0.95)},
          {"samples", s.ms.size()}};
}

void print_status(int shown, int total, double fps, uint64_t dropped, double latency_ms,
                  const std::map<std::string, StageSamples>& stages, bool tty) {
  std::string line = "run: frame " + std::to_string(shown) +
                     (total > 0 ? "/" + std::to_string(total) : "") + ", " +
                     std::to_string(fps).substr(0, 5) + " fps, dropped " +
                     std::to_string(dropped) + ", latency " +
                     std::to_string(int(latency_ms)) + " ms |";
  for (const auto& [name, s] : stages)
    if (!s.ms.empty()) line += " " + name + " " + std::to_string(int(s.ms.back())) + " ms";
  if (tty)
    std::fprintf(stderr, "\r%s\033[K", line.c_str());
  else if (shown % 10 == 0 || shown == total)
    std::fprintf(stderr, "%s\n", line.c_str());
}
}  // namespace

bool sink_shows_windows(const std::string& sink) { return sink.rfind("window", 0) == 0; }

core::Result<RunResult> run(gpu::Context& ctx, const RunOptions& given) {
  RunOptions o = given;
  if (o.frames < 0 || o.duration_s < 0) return make_error("run: --frames and --duration must not be negative");
  if (o.sink.rfind("files:", 0) == 0) {
    o.out = o.sink.substr(6);
    o.sink = "files";
  }
  std::optional<display::WindowSinkOptions> window_options;
  if (sink_shows_windows(o.sink)) {
    auto w = display::parse_window_sink(o.sink);
    if (!w) return w.error();
    if (!o.windowing) return make_error("--sink " + o.sink + ": windowing is not started");
    window_options = w.value();
  } else if (o.sink != "files" && o.sink != "null") {
    return make_error("--sink: '" + o.sink + "' is not files[:DIR], null, window or window:headset");
  }
  if (o.sink == "files" && o.out.empty()) return make_error("run: the files sink needs --out DIR (or files:DIR)");
  auto run_scene = resolve_scene(o.scene);
  if (!run_scene) return run_scene.error();
  auto loaded = scene::load_scene(run_scene.value().file);
  if (!loaded) return loaded.error();
  scene::Scene& sc = loaded.value();
  std::vector<scene::Eye> eyes;
  for (scene::Eye e : {scene::Eye::left, scene::Eye::right})
    if (!render::find_camera(sc, e).is_null()) eyes.push_back(e);
  if (eyes.empty()) return make_error(run_scene.value().file.string() + ": no RigCamera in the scene");

  // What the device can do sets the defaults; the choices are printed and recorded.
  const DeviceDefaults defaults = device_defaults(ctx);
  FramePipelineSettings settings;
  settings.width_px = o.width_px > 0 ? o.width_px : defaults.width_px;
  settings.height_px = o.height_px > 0 ? o.height_px : defaults.height_px;

  std::string source_text = o.source;
  if (source_text.empty()) {
    auto s = default_source(sc, run_scene.value().file);
    if (!s) return s.error();
    source_text = s.value();
  }
  auto spec = parse_source_spec(source_text);
  if (!spec) return spec.error();
  SourceOptions so;
  so.schedule = o.schedule;
  so.width = settings.width_px;
  so.height = settings.height_px;
  so.accum_grid = o.accum_grid;
  so.ground_truth = false;
  so.realtime = o.realtime;
  auto opened_threads = open_capture_threads(spec.value(), so);
  if (!opened_threads) return opened_threads.error();
  std::vector<std::unique_ptr<CaptureThread>> threads = std::move(opened_threads.value());
  const size_t stack_size = threads[0]->source().schedule.stack_size();
  std::string motion_reason = "given";
  if (o.motion) {
    settings.motion = *o.motion;
  } else if (spec.value().kind == "playback" &&
             rig::load_capture(spec.value().targets[0]).value().frames.size() <= stack_size) {
    settings.motion = motion::FlowMethod::none;
    motion_reason = "a recording of one sweep (a still stack) is shown as captured";
  } else {
    settings.motion = defaults.motion;
    motion_reason = defaults.software ? "DIS: the fastest flow on a software device"
                                      : "PatchMatch, the paper's method, on a GPU";
  }
  const std::string size_text =
      std::to_string(settings.width_px) + "x" + std::to_string(settings.height_px);
  core::log_info("run: device " + ctx.device_name() +
                 (defaults.software ? " (a software rasterizer: preview size " : " (size ") +
                 size_text + (o.width_px > 0 ? ", as asked)" : ")") + ", motion " +
                 motion::flow_method_name(settings.motion) + " (" + motion_reason + ")");

  auto pipeline = FramePipeline::create(ctx, std::move(loaded.value()), settings);
  if (!pipeline) return pipeline.error();
  FramePipeline& p = *pipeline.value();
  std::string gaze_text = "none: the layout's centre";
  if (!o.gaze.empty()) {
    auto tracker = display::open_eye_tracker(o.gaze);
    if (!tracker) return tracker.error();
    gaze_text = tracker.value()->describe();
    p.set_tracker(std::move(tracker.value()));
  }
  std::unique_ptr<rig::LensDriver> display_lens;
  if (!o.display_lens.empty()) {
    auto lens = open_display_lens(o.display_lens);
    if (!lens) return lens.error();
    display_lens = std::move(lens.value());
    p.set_display_lens(display_lens.get());
  }
  display::FileSink* file_sink = nullptr;
  if (o.sink == "files") {
    display::FileSinkOptions fo;
    fo.perceive_at_vergence = true;
    auto sink = std::make_unique<display::FileSink>(o.out, p.layout(), fo);
    file_sink = sink.get();
    p.set_sink(std::move(sink));
  } else if (window_options) {
    window_options->eyes.clear();
    for (scene::Eye e : eyes) window_options->eyes.push_back(scene::eye_name(e));
    auto sink = display::WindowSink::create(ctx, *o.windowing, p.layout(), settings.width_px,
                                            settings.height_px, *window_options);
    if (!sink) return sink.error();
    p.set_sink(std::move(sink.value()));
  } else {
    p.set_sink(std::make_unique<display::NullSink>());
  }
  std::optional<BundleWatcher> watcher;
  if (!o.watch.empty()) {
    watcher.emplace(o.watch, run_scene.value().manifest_text, o.watch_interval_ms);
    // A loop started from one of the target's releases keeps it from being pruned.
    if (!run_scene.value().bundle.empty()) (void)mark_running(o.watch, run_scene.value().bundle);
  }

  for (auto& t : threads)
    if (auto s = t->start(o.pipelined); !s) return s.error();
  std::map<std::string, StageSamples> stages;
  std::vector<double> latencies_ms;
  json rss = json::array();
  std::vector<uint64_t> last_index(threads.size(), UINT64_MAX);
  uint64_t motion_restarts = 0;
  uint64_t clamped_eye_frames = 0;  // the volume kept inside what the capture covers
  int shown = 0;
  const int64_t start_ns = steady_ns();
  const bool tty = o.status_line && isatty(STDERR_FILENO);
  std::string ended = "frames";
  core::Status failure = core::ok_status();
  auto elapsed_s = [&] { return (steady_ns() - start_ns) * 1e-9; };
  while (true) {
    if (o.stop && o.stop->load()) { ended = "signal"; break; }
    if (p.sink()->stop_requested()) { ended = "window closed"; break; }
    if (o.frames > 0 && shown >= o.frames) break;
    if (o.duration_s > 0 && elapsed_s() >= o.duration_s) { ended = "duration"; break; }
    if (watcher && watcher->poll(p) && o.source.empty() && !watcher->swapped_source().empty()) {
      // The default source follows the scene: the new bundle's own recording.
      auto new_spec = parse_source_spec(watcher->swapped_source());
      auto fresh = new_spec ? open_capture_threads(new_spec.value(), so)
                            : core::Result<std::vector<std::unique_ptr<CaptureThread>>>(new_spec.error());
      if (!fresh) { failure = fresh.error(); break; }
      for (auto& t : threads) t->stop();
      threads = std::move(fresh.value());
      for (auto& t : threads)
        if (auto s = t->start(o.pipelined); !s) failure = s;
      if (!failure) break;
      last_index.assign(threads.size(), UINT64_MAX);
    }
    std::vector<CapturedStack> got;
    bool source_ended = false;
    for (auto& t : threads) {
      auto s = t->take_newest(std::chrono::milliseconds(200));
      if (s) { got.push_back(std::move(*s)); continue; }
      source_ended = t->finished();
      break;
    }
    if (source_ended) {
      for (auto& t : threads)
        if (auto e = t->error()) failure = make_error(t->describe() + ": " + e->message);
      ended = "source";
      break;
    }
    if (got.size() != threads.size()) continue;
    for (size_t i = 0; i < got.size(); ++i) stages["capture"].ms.push_back(got[i].capture_ms);
    for (scene::Eye eye : eyes) {
      const size_t ti = (eye == scene::Eye::right && threads.size() > 1) ? 1 : 0;
      const CapturedStack& c = got[ti];
      const bool restart = last_index[ti] != UINT64_MAX && c.stack.index != last_index[ti] + 1 &&
                           eye == eyes.front();
      motion_restarts += restart;
      auto frame = p.process(eye, c.stack, steady_ns() - start_ns, restart);
      if (!frame) { failure = frame.error(); break; }
      if (frame.value().display.clamped) ++clamped_eye_frames;
      if (auto s = p.present(frame.value(), shown); !s) { failure = s; break; }
      latencies_ms.push_back((steady_ns() - c.completed_ns) * 1e-6);
      for (const StageTime& st : frame.value().stages) {
        stages[st.stage].ms.push_back(st.ms);
        stages[st.stage].gpu_ms.push_back(st.gpu_ms);
      }
    }
    if (!failure) break;
    for (size_t i = 0; i < got.size(); ++i) last_index[i] = got[i].stack.index;
    ++shown;
    if (shown == 1 || shown % 30 == 0) rss.push_back({{"frame", shown}, {"rss_mb", resident_mb()}});
    uint64_t dropped = 0;
    for (auto& t : threads) dropped += t->dropped_stacks();
    if (o.on_frame) o.on_frame(shown);
    if (o.status_line)
      print_status(shown, o.frames, shown / std::max(elapsed_s(), 1e-9), dropped,
                   latencies_ms.back(), stages, tty);
  }
  const double seconds = elapsed_s();
  for (auto& t : threads) t->stop();
  if (tty) std::fprintf(stderr, "\n");
  if (auto s = p.sink()->close(); !s && failure) failure = s;

  RunResult r;
  r.frames = shown;
  uint64_t incomplete = 0, captured = 0;
  for (auto& t : threads) {
    r.dropped += t->dropped_stacks();
    incomplete += t->incomplete_stacks();
    captured += t->stacks();
  }
  r.fps = seconds > 0 ? shown / seconds : 0;
  r.scene_swaps = watcher ? watcher->swaps() : 0;
  json stage_doc = json::object();
  double serial_ms = 0;  // a frame's stages one after another: what no overlap would give
  for (const auto& [name, s] : stages) {
    stage_doc[name] = stage_json(s);
    serial_ms += percentile(s.ms, 0.5) * (name == "capture" ? double(threads.size()) : double(eyes.size()));
  }
  json sources = json::array();
  for (auto& t : threads)
    sources.push_back({{"source", t->describe()}, {"info", json::parse(t->source().info_json)}});
  json doc = {{"frames", shown},
              {"dropped", r.dropped},
              {"fps", r.fps},
              {"device", ctx.device_name()},
              {"size", size_text},
              {"stages", stage_doc},
              {"latency_ms", {{"p50", percentile(latencies_ms, 0.5)},
                              {"p95", percentile(latencies_ms, 0.95)}}},
              {"software_device", defaults.software},
              {"pipelined", o.pipelined},
              // A camera or paced source is read continuously (the newest stack wins); an
              // unpaced one is captured one stack ahead of the loop.
              {"capture_free_running", spec.value().kind == "aravis" || so.realtime},
              {"motion", motion::flow_method_name(settings.motion)},
              {"motion_reason", motion_reason},
              {"motion_restarts", motion_restarts},
              {"volume_clamped_eye_frames", clamped_eye_frames},
              {"scene", run_scene.value().file.string()},
              {"eyes", eyes.size()},
              {"sources", sources},
              {"gaze", gaze_text},
              {"sink", o.sink},
              {"stacks_captured", captured},
              {"incomplete_stacks", incomplete},
              {"seconds", seconds},
              {"serial_ms_per_frame", serial_ms},
              {"ended_by", failure ? ended : "error"},
              {"scene_swaps", r.scene_swaps},
              {"display_lens", display_lens ? display_lens->describe() : "none"},
              {"display_lens_commands", p.lens_commands()},
              {"display_lens_errors", p.lens_errors()},
              {"rss", rss}};
  if (file_sink) doc["files_written"] = file_sink->written().size();
  r.stats_json = doc.dump(2) + "\n";
  r.stats = !o.stats.empty() ? o.stats : (o.out.empty() ? fs::path() : o.out / "run.json");
  if (!r.stats.empty()) {
    std::error_code ec;
    if (r.stats.has_parent_path()) fs::create_directories(r.stats.parent_path(), ec);
    if (auto s = core::write_text_file_atomically(r.stats, r.stats_json); !s) return s.error();
  }
  for (auto& t : threads)
    if (const gpu::Context* c = t->source().own_context.get(); c && c->validation_error_count())
      return make_error("run: Vulkan validation reported errors in the synthetic source");
  if (!failure) return failure.error();
  return r;
}

}  // namespace mrfs::pipeline
