// A display sink that shows panels in windows (engine/platform).
//
// Debug mode (the default): one window, a row per eye, each row the eye's panels (near first)
// and the view perceived when focused at the frame's vergence, at processing resolution
// (scaled down to fit the screen). A frame is shown when the last eye of the pair arrives.
// Headset mode: one borderless window per eye and panel, each covering its monitor (a layered
// display's panels are monitors seen through beam splitters), in the order left panel 0, left
// panel 1, ..., right panel 0, ...; each panel image is shown as it arrives.
// Windows are paced by their swapchains (FIFO). Closing a window asks the run to stop.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "engine/platform/window.h"
#include "runtime/display/display_sink.h"
#include "runtime/display/layout.h"

namespace mrfs::display {

struct WindowSinkOptions {
  std::vector<std::string> eyes = {"left", "right"};  // the streams of one frame, in order
  bool headset = false;
  std::vector<int> monitors;  // headset mode: one per eye and panel (empty: 0, 1, 2, ...)
  int gap_px = 4;             // debug mode: between tiles
};

// Parses a --sink spec: "window" (debug) or "window:headset[:M0,M1,...]".
core::Result<WindowSinkOptions> parse_window_sink(const std::string& spec);

class WindowSink : public DisplaySink {
 public:
  static core::Result<std::unique_ptr<WindowSink>> create(gpu::Context& ctx,
                                                          platform::Windowing& windowing,
                                                          Layout layout, int panel_width,
                                                          int panel_height,
                                                          WindowSinkOptions options);
  core::Status present(const DisplayFrame& frame) override;
  core::Status close() override;
  bool stop_requested() const override;

  // Debug mode: the image the window shows for the last complete frame (before fitting).
  const image::Image& last_tiled() const { return tiled_; }
  const std::vector<std::unique_ptr<platform::Window>>& windows() const { return windows_; }

 private:
  WindowSink(platform::Windowing& windowing, Layout layout, WindowSinkOptions options)
      : windowing_(windowing), layout_(std::move(layout)), options_(std::move(options)) {}
  image::Image tile_row(const DisplayFrame& frame) const;

  platform::Windowing& windowing_;
  Layout layout_;
  WindowSinkOptions options_;
  std::vector<std::unique_ptr<platform::Window>> windows_;
  std::vector<image::Image> rows_;  // debug mode: the latest row per eye
  image::Image tiled_;
  bool closed_ = false;
};

}  // namespace mrfs::display
