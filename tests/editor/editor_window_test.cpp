// The editor's window on an X screen (a private Xvfb unless $DISPLAY is set), driven with real
// X input events (xdotool) the way a user drives it.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "editor/document/document.h"
#include "engine/core/file_io.h"
#include "engine/image/png_io.h"
#include "engine/platform/window.h"
#include "tests/pipeline/demo_fixture.h"
#include "tests/support/test_support.h"

namespace mrfs::editor {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

// The editor as a child process; killed at the end if it is still running.
class EditorProcess {
 public:
  EditorProcess(const std::vector<std::string>& args, const fs::path& ui_map, const fs::path& log) {
    pid_ = fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      setenv("MRFS_EDITOR_UI_MAP", ui_map.c_str(), 1);
      setenv("MRFS_VALIDATION", "1", 1);
      std::vector<char*> argv;
      const std::string binary = MRFS_EDITOR_BINARY;
      argv.push_back(const_cast<char*>(binary.c_str()));
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(binary.c_str(), argv.data());
      _exit(127);
    }
  }
  ~EditorProcess() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  // The exit status, waiting at most `seconds`; -1 if it is still running.
  int wait(int seconds) {
    for (int i = 0; i < seconds * 20; ++i) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      sleep_ms(50);
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
};

// The UI map once it names `key` (the editor writes it every frame).
json wait_for_map(const fs::path& map, const std::string& key) {
  for (int i = 0; i < 600; ++i) {
    auto text = core::read_text_file(map);
    if (text) {
      const json j = json::parse(text.value(), nullptr, false);
      if (j.is_object() && j.contains(key)) return j;
    }
    sleep_ms(50);
  }
  ADD_FAILURE() << map << " never named " << key;
  return json::object();
}

std::string xdotool(const std::string& args) {
  std::string out;
  EXPECT_EQ(test::run_command("xdotool " + args, out), 0) << args << ": " << out;
  return out;
}

// The centre of a UI map rectangle, or a point a fraction across it.
std::string at(const json& rect, double fx = 0.5, double fy = 0.5) {
  const int x = int(rect[0].get<int>() + fx * rect[2].get<int>());
  const int y = int(rect[1].get<int>() + fy * rect[3].get<int>());
  return std::to_string(x) + " " + std::to_string(y);
}

std::string read(const fs::path& p) {
  auto t = core::read_text_file(p);
  return t ? t.value() : "";
}

// The frames the editor has drawn so far (the UI map's "frame"); 0 before the first.
uint64_t frames_drawn(const fs::path& map) {
  const json j = json::parse(read(map), nullptr, false);
  return j.is_object() && j.contains("frame") ? j["frame"].get<uint64_t>() : 0;
}

// Waits until the editor has drawn a few more frames. It polls events at the start of a frame,
// so the input sent before this call has then been handled, however slow its frames are (under
// the sanitizers one takes a few hundred ms): fixed sleeps let a press and the moves after it
// arrive in one frame, and ImGui then sees the press where the moves ended.
void wait_frames(const fs::path& map) {
  const uint64_t from = frames_drawn(map);
  for (int i = 0; i < 1200; ++i) {
    if (frames_drawn(map) >= from + 3) return;
    sleep_ms(25);
  }
  ADD_FAILURE() << "the editor drew no frames for 30 s";
}

std::string wait_for_change(const fs::path& file, const std::string& from) {
  for (int i = 0; i < 200; ++i) {
    const std::string now = read(file);
    if (now != from) return now;
    sleep_ms(50);
  }
  ADD_FAILURE() << file << " did not change";
  return from;
}

TEST(EditorWindow, TheViewportShowsThePreviewOverTheCaptureAndRealInputEditsUndoesAndSaves) {
  test::ensure_x_screen();
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  // Saved once by the editor's own writer, so later saves compare byte for byte.
  Document normalise;
  ASSERT_TRUE(normalise.open(scene));
  ASSERT_TRUE(normalise.save());
  const std::string original = read(scene);
  const float x_before =
      normalise.scene().registry.get<scene::Transform>(normalise.find("grey box (1.2 m)")).translation.x;
  std::ofstream(dir / "look.txt") << "capture-seek 4\nscreenshot " << (dir / "preview.png").string() << "\n";
  const fs::path map = dir / "ui_map.json";
  EditorProcess editor({scene.string(), "--script", (dir / "look.txt").string(), "--size", "96x56"},
                       map, dir / "editor.log");
  json rects = wait_for_map(map, "hierarchy/grey box (1.2 m)");
  ASSERT_FALSE(rects.empty()) << read(dir / "editor.log");
  for (int i = 0; i < 100 && !fs::exists(dir / "preview.png"); ++i) sleep_ms(50);
  wait_frames(map);  // the picture is on the screen

  // 1. The viewport's picture is the preview the script saved, fitted into the pane.
  std::string out;
  ASSERT_EQ(test::run_command("import -window root " + (dir / "screen.png").string(), out), 0) << out;
  auto shot = image::read_png(dir / "screen.png", image::PngEncoding::raw);
  auto preview = image::read_png(dir / "preview.png", image::PngEncoding::srgb);
  ASSERT_TRUE(shot && preview);
  const json& r = rects["viewport/picture"];
  const int x0 = r[0], y0 = r[1], w = r[2], h = r[3];
  ASSERT_GT(w, 200);
  const std::vector<uint32_t> want = platform::fit_to_area(preview.value(), w, h);
  int worst = 0;
  double total = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        const int expected = int(want[size_t(y) * w + x] >> (16 - 8 * c) & 255);
        const int got = int(std::lround(shot.value().at(x0 + x, y0 + y, c) * 255.0f));
        worst = std::max(worst, std::abs(got - expected));
        total += std::abs(got - expected);
      }
  // Tolerance: the PNG round trip (sRGB to linear and back) moves a value by at most 2 levels.
  EXPECT_LE(worst, 2);
  EXPECT_LT(total / (3.0 * w * h), 0.5);

  // 2. Click an entity in the hierarchy, drag its translation's x in the inspector, save.
  xdotool("mousemove " + at(rects["hierarchy/grey box (1.2 m)"], 0.3) + " click 1");
  wait_frames(map);
  rects = wait_for_map(map, "inspector/Transform.translation");
  const json field = rects["inspector/Transform.translation"];
  xdotool("mousemove " + at(field, 0.15) + " mousedown 1");
  for (int step = 1; step <= 6; ++step) {
    wait_frames(map);
    xdotool("mousemove_relative -- 10 0");
  }
  wait_frames(map);
  xdotool("mouseup 1");
  wait_frames(map);
  xdotool("key ctrl+s");
  const std::string dragged = wait_for_change(scene, original);
  Document check;
  ASSERT_TRUE(check.open(scene));
  const core::Entity box = check.find("grey box (1.2 m)");
  ASSERT_FALSE(box.is_null());
  const float x_after = check.scene().registry.get<scene::Transform>(box).translation.x;
  EXPECT_GT(x_after, x_before + 0.01f) << "the drag to the right moves the box to +x";
  EXPECT_LT(x_after, x_before + 1.0f) << "a drag of 60 px is not a jump of metres";

  // 3. Ctrl+Z undoes the whole drag in one step; the saved file is the original, byte for byte.
  xdotool("key ctrl+z");
  wait_frames(map);
  xdotool("key ctrl+s");
  EXPECT_EQ(wait_for_change(scene, dragged), original);

  // 4. F frames the selection in the free camera; dragging the gizmo's x handle outwards
  // moves it to +x; Ctrl+Z takes the whole drag back.
  xdotool("key f");
  wait_frames(map);
  rects = wait_for_map(map, "gizmo/x");
  const json tip = rects["gizmo/x"], origin_rect = rects["gizmo/y"];
  const int tx = tip[0].get<int>() + 2, ty = tip[1].get<int>() + 2;
  xdotool("mousemove " + std::to_string(tx) + " " + std::to_string(ty) + " mousedown 1");
  // Outwards: away from where the handles meet (the y handle's tip is near that origin's x).
  const int step = tx >= origin_rect[0].get<int>() ? 8 : -8;
  for (int i = 0; i < 5; ++i) {
    wait_frames(map);
    xdotool("mousemove_relative -- " + std::to_string(step) + " 0");
  }
  wait_frames(map);
  xdotool("mouseup 1");
  wait_frames(map);
  xdotool("key ctrl+s");
  const std::string moved = wait_for_change(scene, original);
  Document after_gizmo;
  ASSERT_TRUE(after_gizmo.open(scene));
  EXPECT_GT(after_gizmo.scene().registry.get<scene::Transform>(after_gizmo.find("grey box (1.2 m)")).translation.x,
            x_before + 0.01f);
  xdotool("key ctrl+z");
  wait_frames(map);
  xdotool("key ctrl+s");
  EXPECT_EQ(wait_for_change(scene, moved), original);

  // 5. A click on the box in the free view's picture (framed at its centre) picks the mesh
  // that draws it; Delete removes that entity; Ctrl+Z brings it back.
  xdotool("mousemove " + at(rects["viewport/picture"]) + " click 1");
  wait_frames(map);
  xdotool("key Delete");
  wait_frames(map);
  xdotool("key ctrl+s");
  const std::string picked_and_deleted = wait_for_change(scene, original);
  Document after_pick;
  ASSERT_TRUE(after_pick.open(scene));
  EXPECT_TRUE(after_pick.find("box01").is_null()) << "the click picked the box's mesh";
  EXPECT_FALSE(after_pick.find("grey box (1.2 m)").is_null()) << "and only that entity";
  xdotool("key ctrl+z");
  wait_frames(map);
  xdotool("key ctrl+s");
  EXPECT_EQ(wait_for_change(scene, picked_and_deleted), original);

  // 6. Ctrl+Q with unsaved changes asks and keeps running; Cancel goes back to the work.
  rects = wait_for_map(map, "hierarchy/grey box (1.2 m)");
  xdotool("mousemove " + at(rects["hierarchy/grey box (1.2 m)"], 0.3) + " click 1");
  wait_frames(map);
  xdotool("key ctrl+d");  // duplicate it: an unsaved change
  wait_frames(map);
  xdotool("key ctrl+q");
  rects = wait_for_map(map, "dialog/Cancel");
  ASSERT_TRUE(rects.contains("dialog/Quit without saving"));
  EXPECT_EQ(editor.wait(1), -1) << "the editor quit with unsaved changes without asking";
  xdotool("mousemove " + at(rects["dialog/Cancel"]) + " click 1");
  wait_frames(map);
  EXPECT_EQ(editor.wait(1), -1) << "Cancel keeps the editor open";
  xdotool("key ctrl+z");  // back to what is saved
  wait_frames(map);

  // 7. Ctrl+Q with nothing unsaved closes the editor cleanly (no validation errors), and the
  // file is the one saved.
  xdotool("key ctrl+q");
  EXPECT_EQ(editor.wait(20), 0) << read(dir / "editor.log");
  EXPECT_EQ(read(scene), original);
}

}  // namespace
}  // namespace mrfs::editor
