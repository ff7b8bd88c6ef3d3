#include "runtime/display/window_sink.h"

#include <algorithm>
#include <cmath>

#include "runtime/display/decomposer.h"

namespace mrfs::display {
using core::make_error;

core::Result<WindowSinkOptions> parse_window_sink(const std::string& spec) {
  WindowSinkOptions o;
  if (spec == "window") return o;
  const std::string headset = "window:headset";
  if (spec.rfind(headset, 0) != 0)
    return make_error("--sink '" + spec + "': expected window or window:headset[:M0,M1,...]");
  o.headset = true;
  if (spec.size() == headset.size()) return o;
  if (spec[headset.size()] != ':')
    return make_error("--sink '" + spec + "': expected window:headset:M0,M1,...");
  const std::string list = spec.substr(headset.size() + 1);
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string part = list.substr(start, comma - start);
    if (part.empty() || part.size() > 4 || part.find_first_not_of("0123456789") != std::string::npos)
      return make_error("--sink '" + spec + "': monitor '" + part + "' is not a monitor number");
    o.monitors.push_back(std::stoi(part));
    start = comma + 1;
  }
  return o;
}

core::Result<std::unique_ptr<WindowSink>> WindowSink::create(
    gpu::Context& ctx, platform::Windowing& windowing, Layout layout, int panel_width,
    int panel_height, WindowSinkOptions options) {
  if (options.eyes.empty()) return make_error("window sink: no eyes to show");
  std::unique_ptr<WindowSink> sink(new WindowSink(windowing, std::move(layout), options));
  const int eyes = int(options.eyes.size()), panels = sink->layout_.panels;
  if (options.headset) {
    if (!options.monitors.empty() && int(options.monitors.size()) != eyes * panels)
      return make_error("window sink: " + std::to_string(options.monitors.size()) +
                        " monitors given for " + std::to_string(eyes * panels) +
                        " panels (" + std::to_string(eyes) + " eyes x " + std::to_string(panels) +
                        ")");
    const int connected = int(windowing.monitors().size());
    for (int e = 0; e < eyes; ++e)
      for (int k = 0; k < panels; ++k) {
        const int i = e * panels + k;
        const int monitor = options.monitors.empty() ? i : options.monitors[i];
        if (monitor >= connected)
          return make_error("window sink: the " + options.eyes[e] + " eye's panel " +
                            std::to_string(k) + " is on monitor " + std::to_string(monitor) +
                            ", but " + std::to_string(connected) + " are connected");
        auto w = platform::Window::create(
            ctx, {.title = "mrfs " + options.eyes[e] + " panel " + std::to_string(k),
                  .monitor = monitor});
        if (!w) return w.error();
        sink->windows_.push_back(std::move(w.value()));
      }
    return sink;
  }
  // Debug: the tiled frame at 1:1 where the screen allows, else scaled down to fit it.
  const int columns = panels + 1, gap = options.gap_px;
  int width = columns * panel_width + (columns - 1) * gap;
  int height = eyes * panel_height + (eyes - 1) * gap;
  const auto monitors = windowing.monitors();
  if (!monitors.empty()) {
    const double fit = std::min({1.0, 0.9 * monitors[0].width / width,
                                 0.9 * monitors[0].height / height});
    width = std::max(1, int(std::floor(width * fit)));
    height = std::max(1, int(std::floor(height * fit)));
  }
  auto w = platform::Window::create(ctx, {.title = "mrfs panels", .width = width,
                                          .height = height});
  if (!w) return w.error();
  sink->windows_.push_back(std::move(w.value()));
  sink->rows_.resize(options.eyes.size());
  return sink;
}

// One eye's panels and its perceived view at the vergence, side by side.
image::Image WindowSink::tile_row(const DisplayFrame& frame) const {
  std::vector<image::Image> tiles;
  for (const auto& p : frame.panels) tiles.push_back(image::to_rgb(p));
  const PanelImages shown{frame.panels, frame.panel_D, {}};
  tiles.push_back(image::to_rgb(perceive(shown, layout_, frame.vergence_D)));
  return image::tile(tiles, int(tiles.size()), options_.gap_px, 0.0f);
}

core::Status WindowSink::present(const DisplayFrame& frame) {
  if (closed_) return make_error("the window sink is closed");
  if (int(frame.panels.size()) != layout_.panels)
    return make_error("window sink: frame " + std::to_string(frame.sequence) + " has " +
                      std::to_string(frame.panels.size()) + " panels, the windows show " +
                      std::to_string(layout_.panels));
  windowing_.poll_events();
  const auto eye = std::find(options_.eyes.begin(), options_.eyes.end(),
                             frame.eye.empty() ? options_.eyes.front() : frame.eye);
  if (eye == options_.eyes.end())
    return make_error("window sink: frame " + std::to_string(frame.sequence) + " is for eye '" +
                      frame.eye + "', which has no window");
  const size_t e = size_t(eye - options_.eyes.begin());
  if (options_.headset) {
    for (int k = 0; k < layout_.panels; ++k)
      if (auto s = windows_[e * layout_.panels + k]->show(frame.panels[k]); !s) return s;
    return core::ok_status();
  }
  rows_[e] = tile_row(frame);
  if (e + 1 != rows_.size()) return core::ok_status();  // shown when the pair is complete
  for (auto& row : rows_)
    if (row.empty()) row = image::Image(rows_[e].width, rows_[e].height, 3, 0.0f);
  tiled_ = image::tile(rows_, 1, options_.gap_px, 0.0f);
  return windows_[0]->show(tiled_);
}

core::Status WindowSink::close() {
  closed_ = true;
  windows_.clear();
  return core::ok_status();
}

bool WindowSink::stop_requested() const {
  for (const auto& w : windows_)
    if (w->close_requested()) return true;
  return false;
}

}  // namespace mrfs::display
