// mrfs-editor: the scene editor. With a window: the panes over the document and the viewport's
// preview (editor/ui); a script, if given, runs one command a frame in it. Headless: the
// script runs on the document and an offscreen viewport only.
//
//   mrfs-editor [scene.mrscene] [--script FILE] [--headless] [--size WxH]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

#include "editor/document/script.h"
#include "editor/preview/preview.h"
#include "editor/ui/editor_ui.h"
#include "editor/ui/ui_renderer.h"
#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/core/memory.h"
#include "engine/platform/window.h"

namespace {
using namespace mrfs;
using editor::Document;

const char* usage =
    "usage: mrfs-editor [scene.mrscene] [--script FILE] [--headless] [--size WxH]\n"
    "       mrfs-editor <scene.mrscene> --bench FILE.json [--size WxH]\n"
    "  Opens the editor on the scene (a new one if none). --script runs editor commands from\n"
    "  FILE, one a line (README, \"Editor\"); --headless runs them without a window, with the\n"
    "  viewport rendered offscreen at WxH (default 256x150). Exits non-zero naming the line\n"
    "  that failed. --bench times the viewport at 1024x602 and a focus change at WxH.\n";

int fail(const std::string& message) {
  std::fprintf(stderr, "mrfs-editor: %s\n", message.c_str());
  return 1;
}

struct Options {
  std::string scene, script, bench;
  bool headless = false;
  editor::PreviewSettings preview;
};

int run_headless(const Options& o, Document& document) {
  if (o.script.empty()) return fail("--headless needs --script FILE\n" + std::string(usage));
  auto ctx = gpu::Context::create(gpu::ContextOptions::from_environment());
  if (!ctx) return fail(ctx.error().message);
  auto preview = editor::Preview::create(*ctx.value(), o.preview);
  if (!preview) return fail(preview.error().message);
  editor::PreviewCommands view(document, *preview.value());
  editor::ScriptRunner runner(document, &view);
  runner.set_log([](const std::string& line) { std::printf("%s\n", line.c_str()); });
  if (auto s = runner.run_file(o.script); !s) return fail(s.error().message);
  if (document.dirty())
    std::fprintf(stderr, "mrfs-editor: the script ended with unsaved changes (not saved)\n");
  if (ctx.value()->validation_error_count() > 0) return fail("Vulkan validation reported errors");
  return 0;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// How fast the editor answers on this device: the viewport's frame over the capture at the
// paper's 1024x602, and the time from a new focus on the slider to its image at the preview
// size (the captured sweep is already read: the slider moves over one frame).
int run_bench(const Options& o, Document& document) {
  if (o.scene.empty()) return fail("--bench needs a scene (e.g. content/demo/desk.mrscene)");
  auto ctx = gpu::Context::create(gpu::ContextOptions::from_environment());
  if (!ctx) return fail(ctx.error().message);
  auto time_ms = [](auto&& work) {
    const auto t0 = std::chrono::steady_clock::now();
    work();
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  nlohmann::ordered_json doc = {{"bench", "editor"}, {"device", ctx.value()->device_name()},
                                {"scene", o.scene}};
  std::string error;
  auto measure = [&](int w, int h, auto&& setup, auto&& step, int runs) -> std::vector<double> {
    auto preview = editor::Preview::create(*ctx.value(), {.width_px = w, .height_px = h});
    if (!preview) { error = preview.error().message; return {}; }
    setup(*preview.value());
    if (auto first = preview.value()->render(document); !first) { error = first.error().message; return {}; }
    std::vector<double> ms;
    for (int i = 0; i < runs && error.empty(); ++i)
      ms.push_back(time_ms([&] {
        step(*preview.value(), i);
        if (auto r = preview.value()->render(document); !r) error = r.error().message;
      }));
    return ms;
  };
  const auto viewport = measure(1024, 602, [](editor::Preview&) {}, [](editor::Preview&, int) {}, 5);
  if (!error.empty()) return fail(error);
  const auto focus = measure(
      o.preview.width_px, o.preview.height_px, [](editor::Preview& p) { p.set_focus(3.0); },
      [](editor::Preview& p, int i) { p.set_focus(i % 2 ? 3.0 : 1.0); }, 6);
  if (!error.empty()) return fail(error);
  const auto headset = measure(
      o.preview.width_px, o.preview.height_px,
      [](editor::Preview& p) { p.set_view(editor::ViewMode::headset); p.set_focus(1.5); },
      [](editor::Preview& p, int i) { p.set_focus(i % 2 ? 1.5 : 1.8); }, 6);
  if (!error.empty()) return fail(error);
  const std::string preview_size =
      std::to_string(o.preview.width_px) + "x" + std::to_string(o.preview.height_px);
  doc["viewport_ms"] = {{"size", "1024x602"}, {"p50", median(viewport)}, {"runs", viewport}};
  doc["focus_change_ms"] = {{"size", preview_size}, {"p50", median(focus)}, {"runs", focus}};
  doc["headset_focus_change_ms"] = {{"size", preview_size}, {"p50", median(headset)}, {"runs", headset}};
  const std::string text = doc.dump(2) + "\n";
  if (o.bench == "-") std::fputs(text.c_str(), stdout);
  else if (auto s = core::write_text_file_atomically(o.bench, text); !s) return fail(s.error().message);
  else std::printf("wrote %s\n", o.bench.c_str());
  if (ctx.value()->validation_error_count() > 0) return fail("Vulkan validation reported errors");
  return 0;
}

// Log lines from any thread, shown in the log pane on the UI's thread.
struct LogQueue {
  std::mutex mutex;
  std::deque<std::pair<std::string, bool>> lines;
};

// Writes where the UI drew its rows and fields (MRFS_EDITOR_UI_MAP): tests drive the window
// with real input events at those places. "frame" counts the frames drawn, so that a test can
// wait until the editor has handled the input it sent, however slow the frames are.
void write_ui_map(const editor::EditorUi& ui, uint64_t frame) {
  const char* file = std::getenv("MRFS_EDITOR_UI_MAP");
  if (!file || !*file) return;
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, r] : ui.item_rects()) j[key] = {r.x, r.y, r.width, r.height};
  j["frame"] = frame;
  (void)core::write_text_file_atomically(file, j.dump());
}

int run_window(const Options& o, Document& document) {
  auto windowing = platform::Windowing::create();
  if (!windowing) return fail(windowing.error().message);
  gpu::ContextOptions context_options = gpu::ContextOptions::from_environment();
  context_options.window_extensions = windowing.value()->vulkan_extensions();
  auto ctx = gpu::Context::create(context_options);
  if (!ctx) return fail(ctx.error().message);
  int exit_code = 0;
  {
    auto window = platform::Window::create(
        *ctx.value(), {.title = "mrfs-editor", .width = 1280, .height = 800, .render_target = true});
    if (!window) return fail(window.error().message);
    auto renderer = editor::UiRenderer::create(*ctx.value(), *window.value());
    if (!renderer) return fail(renderer.error().message);
    auto preview = editor::Preview::create(*ctx.value(), o.preview);
    if (!preview) return fail(preview.error().message);
    editor::EditorUi ui(document, *preview.value(), ctx.value()->device_name());
    if (!o.scene.empty() && Document::recoverable_autosave(o.scene)) ui.offer_recovery(o.scene);
    LogQueue queue;
    core::set_log_listener([&queue](core::LogLevel level, std::string_view line) {
      std::lock_guard lock(queue.mutex);
      queue.lines.emplace_back(std::string(line), level >= core::LogLevel::warning);
    });
    editor::PreviewCommands view(document, *preview.value());
    editor::ScriptRunner runner(document, &view);
    runner.set_log([&ui](const std::string& line) { ui.log(line); });
    std::vector<std::string> script;
    if (!o.script.empty()) {
      auto text = core::read_text_file(o.script);
      if (!text) return fail(text.error().message);
      script = editor::script_lines(text.value());
    }
    size_t next_line = 0;
    image::Image picture;
    uint64_t picture_version = 0;
    std::string shown_key;
    double frame_ms = 0, preview_ms = 0;
    uint64_t frames_drawn = 0;
    auto last = std::chrono::steady_clock::now();
    while (!ui.quit_confirmed()) {
      windowing.value()->poll_events();
      const auto now = std::chrono::steady_clock::now();
      frame_ms = std::chrono::duration<double, std::milli>(now - last).count();
      last = now;
      if (window.value()->close_requested()) {
        window.value()->cancel_close();
        ui.request_quit();
      }
      ui.dropped(window.value()->take_dropped_paths());
      {
        std::lock_guard lock(queue.mutex);
        for (auto& [line, error] : queue.lines) ui.log(line, error);
        queue.lines.clear();
      }
      // A script runs one command a frame, so the window shows each step.
      if (next_line < script.size() && !runner.quit_requested()) {
        const std::string& line = script[next_line++];
        if (auto s = runner.run_line(line); !s) {
          std::fprintf(stderr, "mrfs-editor: %s:%zu: %s\n", o.script.c_str(), next_line,
                       s.error().message.c_str());
          exit_code = 1;
          break;
        }
        if (runner.quit_requested()) ui.request_quit();
      }
      if (auto saved = document.autosave_if_due(now); !saved) ui.log(saved.error().message, true);
      ui.advance_playback(now);
      // The viewport is rendered again only when what it shows changed.
      const std::string key = std::to_string(document.revision()) + "|" +
                              std::to_string(document.selected().index) + "|" +
                              preview.value()->state_key();
      if (key != shown_key) {
        const auto t0 = std::chrono::steady_clock::now();
        auto rendered = preview.value()->render(document);
        preview_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (rendered) picture = std::move(rendered.value());
        else ui.log("viewport: " + rendered.error().message, true);
        ++picture_version;
        shown_key = key;
      }
      renderer.value()->new_frame();
      ui.shortcuts(window.value()->take_key_presses());
      const editor::PixelRect where = ui.build(frame_ms, preview_ms);
      if (auto s = renderer.value()->draw(picture, picture_version, where); !s) {
        exit_code = fail(s.error().message);
        break;
      }
      write_ui_map(ui, ++frames_drawn);
    }
    core::set_log_listener({});
  }
  if (ctx.value()->validation_error_count() > 0) return fail("Vulkan validation reported errors");
  return exit_code;
}
}  // namespace

int main(int argc, char** argv) {
  mrfs::core::keep_freed_memory();
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    if (a == "--headless") {
      o.headless = true;
    } else if (a == "--script") {
      if (i + 1 >= argc) return fail("--script needs a file");
      o.script = argv[++i];
    } else if (a == "--bench") {
      if (i + 1 >= argc) return fail("--bench needs a JSON file (or -)");
      o.bench = argv[++i];
    } else if (a == "--size") {
      if (i + 1 >= argc ||
          std::sscanf(argv[++i], "%dx%d", &o.preview.width_px, &o.preview.height_px) != 2)
        return fail("--size: expected WxH");
    } else if (a.rfind("--", 0) == 0) {
      return fail("unknown option " + a + "\n" + usage);
    } else if (o.scene.empty()) {
      o.scene = a;
    } else {
      return fail("one scene at a time\n" + std::string(usage));
    }
  }
  Document document;
  if (!o.scene.empty())
    if (auto s = document.open(o.scene); !s) return fail(s.error().message);
  if (!o.bench.empty()) return run_bench(o, document);
  return o.headless ? run_headless(o, document) : run_window(o, document);
}
