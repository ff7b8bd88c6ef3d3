// The runtime verbs: `run` (the headset loop), `bundle`, `deploy` and `bench run`.
#include <csignal>
#include <cstdio>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "runtime/app/args.h"
#include "runtime/display/window_sink.h"
#include "runtime/eval/run_bench.h"
#include "runtime/pipeline/bundle.h"
#include "runtime/pipeline/run_loop.h"

namespace mrfs::app {
namespace fs = std::filesystem;

namespace {
std::atomic<bool> stop_requested{false};

void on_stop_signal(int) { stop_requested = true; }

// SIGINT and SIGTERM end the run after the frame in progress (run_loop.h).
void catch_stop_signals() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// The options `run` and `bench run` share.
bool parse_run_options(const Args& a, pipeline::RunOptions& o, std::string& error) {
  if (a.has("--source")) o.source = a.options.at("--source");
  if (a.has("--gaze")) o.gaze = a.options.at("--gaze");
  if (a.has("--display-lens")) o.display_lens = a.options.at("--display-lens");
  if (a.has("--sink")) o.sink = a.options.at("--sink");
  if (a.has("--out")) o.out = a.options.at("--out");
  if (a.has("--stats")) o.stats = a.options.at("--stats");
  if (a.has("--watch")) o.watch = a.options.at("--watch");
  if (!parse_count(a, "--frames", o.frames)) return error = "--frames: expected a count", false;
  if (!parse_option(a, "--duration", o.duration_s) || o.duration_s < 0)
    return error = "--duration: expected seconds", false;
  if (a.has("--size") && !parse_size(a.options.at("--size"), o.width_px, o.height_px))
    return error = "--size: expected WxH", false;
  if (a.has("--motion")) {
    auto m = motion::parse_flow_method(a.options.at("--motion"));
    if (!m) return error = "--motion: " + m.error().message, false;
    o.motion = m.value();
  }
  if (!parse_count(a, "--accum-grid", o.accum_grid))
    return error = "--accum-grid: expected a count", false;
  o.realtime = !a.flags.count("--unpaced");
  o.pipelined = !a.flags.count("--serial");
  auto schedule = schedule_from_args(a);
  if (!schedule) return error = schedule.error().message, false;
  o.schedule = schedule.value();
  return true;
}
}  // namespace

int cmd_run(const Args& a) {
  if (a.positional.size() != 1)
    return fail("usage: mrfs run <scene.mrscene | bundle dir> [--source S] [--gaze G] [--sink files[:DIR]|null|window|window:headset[:M,...]] "
                "[--out DIR] [--frames N | --duration S] (see mrfs --help)");
  pipeline::RunOptions o;
  o.scene = a.positional[0];
  std::string error;
  if (!parse_run_options(a, o, error)) return fail(error);
  catch_stop_signals();
  o.stop = &stop_requested;
  // Windows need GLFW started before the Vulkan instance, which is made with its extensions.
  std::unique_ptr<platform::Windowing> windowing;
  gpu::ContextOptions context_options = gpu::ContextOptions::from_environment();
  if (pipeline::sink_shows_windows(o.sink)) {
    if (auto spec = display::parse_window_sink(o.sink); !spec) return fail(spec.error().message);
    auto w = platform::Windowing::create();
    if (!w) return fail(w.error().message);
    windowing = std::move(w.value());
    context_options.window_extensions = windowing->vulkan_extensions();
    o.windowing = windowing.get();
  }
  auto ctx = gpu::Context::create(context_options);
  if (!ctx) return fail(ctx.error().message);
  auto r = pipeline::run(*ctx.value(), o);
  if (!r) return fail(r.error().message);
  std::printf("ran %d frames at %.2f fps, %llu stacks dropped%s\n", r.value().frames,
              r.value().fps, (unsigned long long)r.value().dropped,
              r.value().scene_swaps ? (", " + std::to_string(r.value().scene_swaps) +
                                       " bundles swapped in").c_str()
                                    : "");
  if (!r.value().stats.empty()) std::printf("wrote %s\n", r.value().stats.string().c_str());
  if (ctx.value()->validation_error_count() > 0) return fail("Vulkan validation reported errors");
  return 0;
}

int cmd_bundle(const Args& a) {
  if (a.positional.size() != 1 || !a.has("--out"))
    return fail("usage: mrfs bundle <scene.mrscene> --out <dir>");
  auto m = pipeline::make_bundle(a.positional[0], a.options.at("--out"));
  if (!m) return fail(m.error().message);
  uint64_t bytes = 0;
  for (const auto& f : m.value().files) bytes += f.size;
  std::printf("bundled %s: %zu files, %.1f MB, into %s\n", a.positional[0].c_str(),
              m.value().files.size(), bytes / 1e6, a.options.at("--out").c_str());
  return 0;
}

int cmd_deploy(const Args& a) {
  if (a.positional.size() != 1 || !a.has("--to"))
    return fail("usage: mrfs deploy <scene.mrscene | bundle dir> --to <dir | ssh://[user@]host[:port]/dir>");
  auto r = pipeline::deploy(a.positional[0], a.options.at("--to"));
  if (!r) return fail(r.error().message);
  std::printf("deployed %s to %s: %s is current (%zu files verified there)\n",
              a.positional[0].c_str(), r.value().target.c_str(), r.value().release.c_str(),
              r.value().manifest.files.size());
  return 0;
}

int cmd_bench_run(const Args& a) {
  pipeline::RunOptions base;
  base.scene = a.positional.empty() ? fs::path("content/demo/desk.mrscene")
                                    : fs::path(a.positional[0]);
  base.source = "synthetic:content/synthetic/moving_desk.mrscene";
  base.sink = "null";
  base.frames = 12;
  std::string error;
  if (!parse_run_options(a, base, error)) return fail(error);
  base.sink = "null";
  base.realtime = false;
  base.status_line = false;
  std::vector<std::pair<int, int>> sizes = {{1024, 602}, {256, 150}};
  if (a.has("--sizes")) {
    sizes.clear();
    for (const std::string& s : split_list(a.options.at("--sizes"))) {
      int w = 0, h = 0;
      if (!parse_size(s, w, h)) return fail("--sizes: expected WxH,WxH,...");
      sizes.push_back({w, h});
    }
  }
  return run_with_context([&](gpu::Context& ctx) -> core::Result<std::string> {
    auto text = eval::bench_run(ctx, base, sizes);
    if (!text) return text.error();
    if (a.has("--json"))
      if (auto s = core::write_text_file_atomically(a.options.at("--json"), text.value()); !s)
        return s.error();
    return text;
  });
}

}  // namespace mrfs::app
