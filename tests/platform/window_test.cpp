// Windows on a real X screen (a private Xvfb unless $DISPLAY is set): what a window shows is
// read back from a screenshot of the screen and compared with what was given to it.
#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"

#include "engine/image/png_io.h"
#include "engine/platform/window.h"
#include "runtime/display/file_sink.h"
#include "runtime/display/window_sink.h"
#include "tests/pipeline/demo_fixture.h"
#include "tests/support/test_support.h"

namespace mrfs {
namespace {
namespace fs = std::filesystem;

// GLFW and a validated Vulkan context that can present, shared by the tests of this binary.
struct Screen {
  std::unique_ptr<platform::Windowing> windowing;
  std::unique_ptr<gpu::Context> ctx;
};

Screen& screen() {
  static Screen s = [] {
    Screen made;
    test::ensure_x_screen();
    auto w = platform::Windowing::create();
    if (!w) {
      std::fprintf(stderr, "windowing: %s\n", w.error().message.c_str());
      std::abort();
    }
    made.windowing = std::move(w.value());
    gpu::ContextOptions options;
    options.validation = true;
    options.window_extensions = made.windowing->vulkan_extensions();
    auto c = gpu::Context::create(options);
    if (!c) {
      std::fprintf(stderr, "GPU context: %s\n", c.error().message.c_str());
      std::abort();
    }
    made.ctx = std::move(c.value());
    return made;
  }();
  return s;
}

void expect_no_validation_errors() {
  EXPECT_EQ(screen().ctx->validation_error_count(), 0u);
  for (const auto& m : screen().ctx->validation_messages()) ADD_FAILURE() << "validation: " << m;
}

// The whole X screen as 8-bit values (raw, as stored), channels RGB.
image::Image screenshot(const fs::path& folder, const std::string& name) {
  const fs::path file = folder / (name + ".png");
  std::string output;
  const int rc = test::run_command("import -window root " + file.string(), output);
  EXPECT_EQ(rc, 0) << output;
  auto shot = image::read_png(file, image::PngEncoding::raw);
  EXPECT_TRUE(shot) << (shot ? "" : shot.error().message);
  return shot ? shot.value() : image::Image();
}

// Largest difference, in 8-bit levels, between a w x h region of the screenshot at (x0, y0)
// and packed 0xAARRGGBB pixels.
int max_difference(const image::Image& shot, int x0, int y0, const std::vector<uint32_t>& want,
                   int w, int h) {
  int worst = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const uint32_t p = want[size_t(y) * w + x];
      const int expected[3] = {int(p >> 16 & 255), int(p >> 8 & 255), int(p & 255)};
      for (int c = 0; c < 3; ++c) {
        const int got = int(std::lround(shot.at(x0 + x, y0 + y, c) * 255.0f));
        worst = std::max(worst, std::abs(got - expected[c]));
      }
    }
  return worst;
}

// A colourful test card: horizontal and vertical ramps and a bright square.
image::Image test_card(int w, int h, float phase) {
  image::Image img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      img.at(x, y, 0) = float(x) / (w - 1);
      img.at(x, y, 1) = float(y) / (h - 1);
      img.at(x, y, 2) = 0.5f + 0.5f * std::sin(phase + 0.2f * (x + y));
      if (x > w / 3 && x < w / 2 && y > h / 3 && y < h / 2) img.at(x, y, 0) = 1.0f;
    }
  return img;
}

// Lets the X server draw what was presented before the screenshot is taken.
void settle(platform::Window& window) {
  for (int i = 0; i < 3; ++i) screen().windowing->poll_events();
  (void)window;
}

TEST(Window, ShowsTheImageItIsGivenPixelForPixel) {
  auto& s = screen();
  auto window = platform::Window::create(*s.ctx, {.title = "card", .width = 128, .height = 76});
  ASSERT_TRUE(window) << window.error().message;
  platform::Window& w = *window.value();
  const image::Image card = test_card(128, 76, 0.0f);
  ASSERT_TRUE(w.show(card));
  ASSERT_TRUE(w.show(card));  // FIFO: the second present follows the first to the screen
  settle(w);
  int x = 0, y = 0;
  w.position(x, y);
  const image::Image shot = screenshot(test::temp_dir(), "card");
  ASSERT_GE(shot.width, x + 128);
  EXPECT_LE(max_difference(shot, x, y, platform::fit_to_area(card, 128, 76), 128, 76), 1);
  EXPECT_EQ(w.counters().presented, 2);
  expect_no_validation_errors();
}

TEST(Window, FitsImagesOfAnotherShapeWithBlackBars) {
  // 200x100 into 100x100: scaled to 100x50, centred, black above and below.
  image::Image white(200, 100, 3, 1.0f);
  const std::vector<uint32_t> fitted = platform::fit_to_area(white, 100, 100);
  EXPECT_EQ(fitted[size_t(10) * 100 + 50], 0xFF000000u);  // bar
  EXPECT_EQ(fitted[size_t(50) * 100 + 50], 0xFFFFFFFFu);  // image
  EXPECT_EQ(fitted[size_t(90) * 100 + 50], 0xFF000000u);  // bar
}

TEST(Window, RebuildsItsSwapchainWhenResizedAndSurvivesALostSurface) {
  auto& s = screen();
  auto window = platform::Window::create(*s.ctx, {.title = "resize", .width = 96, .height = 64});
  ASSERT_TRUE(window) << window.error().message;
  platform::Window& w = *window.value();
  ASSERT_TRUE(w.show(test_card(96, 64, 0.0f)));
  w.request_size(160, 100);
  for (int i = 0; i < 20 && w.framebuffer_width() != 160; ++i) s.windowing->poll_events();
  ASSERT_EQ(w.framebuffer_width(), 160);
  const image::Image card = test_card(160, 100, 1.0f);
  ASSERT_TRUE(w.show(card));
  EXPECT_GE(w.counters().swapchain_rebuilds, 1);
  w.simulate_surface_loss();
  ASSERT_TRUE(w.show(card));
  ASSERT_TRUE(w.show(card));
  EXPECT_EQ(w.counters().surface_losses, 1);
  settle(w);
  int x = 0, y = 0;
  w.position(x, y);
  const image::Image shot = screenshot(test::temp_dir(), "resized");
  EXPECT_LE(max_difference(shot, x, y, platform::fit_to_area(card, 160, 100), 160, 100), 1);
  expect_no_validation_errors();
}

TEST(Window, ARequestForAMissingMonitorIsRefusedByName) {
  auto& s = screen();
  auto window = platform::Window::create(*s.ctx, {.title = "panel", .monitor = 7});
  ASSERT_FALSE(window);
  EXPECT_NE(window.error().message.find("monitor 7"), std::string::npos) << window.error().message;
  EXPECT_EQ(s.windowing->monitors().size(), 1u);  // Xvfb has one screen
}

// Two eyes' panels, through the window sink and the files sink: the screenshot of the debug
// window holds, tile for tile, the panel PNGs and perceived views the files sink wrote.
TEST(WindowSink, TheDebugWindowShowsTheFilesSinksImagesOfTheSameFrame) {
  auto& s = screen();
  display::Layout layout;
  layout.panels = 2;
  const int w = 96, h = 56;
  auto sink = display::WindowSink::create(*s.ctx, *s.windowing, layout, w, h, {});
  ASSERT_TRUE(sink) << sink.error().message;
  const fs::path out = test::temp_dir(), folder = out / "files";
  display::FileSinkOptions fo;
  fo.perceive_at_vergence = true;
  display::FileSink files(folder, layout, fo);
  for (const char* eye : {"left", "right"}) {
    display::DisplayFrame frame;
    frame.sequence = 3;
    frame.eye = eye;
    frame.vergence_D = 1.6;
    frame.panel_D = {1.8, 1.2};
    const float phase = std::string(eye) == "left" ? 0.0f : 2.0f;
    frame.panels = {test_card(w, h, phase), test_card(w, h, phase + 1.0f)};
    ASSERT_TRUE(files.present(frame));
    ASSERT_TRUE(sink.value()->present(frame));
  }
  platform::Window& window = *sink.value()->windows()[0];
  ASSERT_EQ(window.framebuffer_width(), 3 * w + 2 * 4);  // two panels and the view, 1:1
  ASSERT_EQ(window.framebuffer_height(), 2 * h + 4);
  ASSERT_FALSE(sink.value()->present(display::DisplayFrame{}));  // 0 panels: refused
  settle(window);
  int x = 0, y = 0;
  window.position(x, y);
  const image::Image shot = screenshot(out, "sink");
  const char* tiles[] = {"frame_000003_panel0.png", "frame_000003_panel1.png",
                         "frame_000003_perceived_vergence.png"};
  for (int row = 0; row < 2; ++row)
    for (int col = 0; col < 3; ++col) {
      const std::string name = std::string(row == 0 ? "left_" : "right_") + tiles[col];
      auto png = image::read_png(folder / name, image::PngEncoding::raw);
      ASSERT_TRUE(png) << name;
      std::vector<uint32_t> want(size_t(w) * h);
      for (int yy = 0; yy < h; ++yy)
        for (int xx = 0; xx < w; ++xx) {
          auto level = [&](int c) { return uint32_t(std::lround(png.value().at(xx, yy, c) * 255)); };
          want[size_t(yy) * w + xx] = 0xFF000000u | level(0) << 16 | level(1) << 8 | level(2);
        }
      EXPECT_LE(max_difference(shot, x + col * (w + 4), y + row * (h + 4), want, w, h), 1)
          << name;
    }
  EXPECT_FALSE(sink.value()->stop_requested());
  ASSERT_TRUE(sink.value()->close());
  expect_no_validation_errors();
}

TEST(WindowSink, HeadsetModeOpensAWindowPerEyeAndPanelOnItsMonitor) {
  auto& s = screen();
  display::Layout layout;
  layout.panels = 2;
  auto refused = display::WindowSink::create(*s.ctx, *s.windowing, layout, 32, 20,
                                             {.headset = true});  // monitors 0..3: one exists
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("monitor 1"), std::string::npos)
      << refused.error().message;
  auto options = display::parse_window_sink("window:headset:0,0,0,0");
  ASSERT_TRUE(options) << options.error().message;
  auto sink = display::WindowSink::create(*s.ctx, *s.windowing, layout, 32, 20, options.value());
  ASSERT_TRUE(sink) << sink.error().message;
  ASSERT_EQ(sink.value()->windows().size(), 4u);
  const platform::Monitor m = s.windowing->monitors()[0];
  display::DisplayFrame frame;
  frame.eye = "right";
  frame.panel_D = {1.8, 1.2};
  frame.panels = {image::Image(32, 20, 3, 1.0f), image::Image(32, 20, 3, 0.0f)};
  ASSERT_TRUE(sink.value()->present(frame));
  for (const auto& w : sink.value()->windows()) {
    EXPECT_EQ(w->framebuffer_width(), m.width);
    EXPECT_EQ(w->framebuffer_height(), m.height);
  }
  EXPECT_EQ(sink.value()->windows()[2]->counters().presented, 1);  // right eye, panel 0
  EXPECT_EQ(sink.value()->windows()[0]->counters().presented, 0);  // left eye: no frame yet
  EXPECT_FALSE(display::parse_window_sink("window:headset:0,x"));
  EXPECT_FALSE(display::parse_window_sink("windows"));
  expect_no_validation_errors();
}

// mrfs run with the debug window, as a user starts it on a desktop.
TEST(WindowSink, RunShowsItsFramesInAWindowFromTheCommandLine) {
  screen();  // $DISPLAY
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  std::string out;
  ASSERT_EQ(test::run_command("MRFS_VALIDATION=1 " + test::binary_path().string() + " run " +
                                  scene.string() + " --frames 3 --size 48x28 --sink window "
                                  "--stats " + (dir / "run.json").string(),
                              out),
            0)
      << out;
  auto text = core::read_text_file(dir / "run.json");
  ASSERT_TRUE(text);
  const auto run = nlohmann::json::parse(text.value());
  EXPECT_EQ(run["sink"], "window");
  EXPECT_EQ(run["frames"], 3);
}

}  // namespace
}  // namespace mrfs
