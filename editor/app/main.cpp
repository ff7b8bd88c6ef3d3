// mrfs-editor: the scene editor. Today it runs editor scripts headless: the document model
// (editor/document) and the viewport's preview rendered offscreen (editor/preview); the window
// with its panes is the next part of the editor to be built.
//
//   mrfs-editor [scene.mrscene] --script FILE --headless [--size WxH]
#include <cstdio>
#include <string>

#include "editor/document/script.h"
#include "editor/preview/preview.h"

namespace {
const char* usage =
    "usage: mrfs-editor [scene.mrscene] --script FILE --headless [--size WxH]\n"
    "  Runs editor commands from FILE, one a line (README, \"Editor\"), on the scene if given,\n"
    "  with the viewport rendered offscreen at WxH (default 256x150); exits non-zero naming the\n"
    "  line that failed.\n";

int fail(const std::string& message) {
  std::fprintf(stderr, "mrfs-editor: %s\n", message.c_str());
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  std::string scene, script;
  bool headless = false;
  mrfs::editor::PreviewSettings preview_settings;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    if (a == "--headless") {
      headless = true;
    } else if (a == "--script") {
      if (i + 1 >= argc) return fail("--script needs a file");
      script = argv[++i];
    } else if (a == "--size") {
      if (i + 1 >= argc ||
          std::sscanf(argv[++i], "%dx%d", &preview_settings.width_px, &preview_settings.height_px) != 2)
        return fail("--size: expected WxH");
    } else if (a.rfind("--", 0) == 0) {
      return fail("unknown option " + a + "\n" + usage);
    } else if (scene.empty()) {
      scene = a;
    } else {
      return fail("one scene at a time\n" + std::string(usage));
    }
  }
  if (!headless)
    return fail("the editor's window is not built yet: run scripts with --script FILE --headless");
  if (script.empty()) return fail("--headless needs --script FILE\n" + std::string(usage));
  mrfs::editor::Document document;
  if (!scene.empty())
    if (auto s = document.open(scene); !s) return fail(s.error().message);
  auto ctx = mrfs::gpu::Context::create(mrfs::gpu::ContextOptions::from_environment());
  if (!ctx) return fail(ctx.error().message);
  auto preview = mrfs::editor::Preview::create(*ctx.value(), preview_settings);
  if (!preview) return fail(preview.error().message);
  mrfs::editor::PreviewCommands view(document, *preview.value());
  mrfs::editor::ScriptRunner runner(document, &view);
  runner.set_log([](const std::string& line) { std::printf("%s\n", line.c_str()); });
  if (auto s = runner.run_file(script); !s) return fail(s.error().message);
  if (document.dirty())
    std::fprintf(stderr, "mrfs-editor: the script ended with unsaved changes (not saved)\n");
  if (ctx.value()->validation_error_count() > 0) return fail("Vulkan validation reported errors");
  return 0;
}
