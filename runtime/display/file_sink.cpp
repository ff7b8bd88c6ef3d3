#include "runtime/display/file_sink.h"

#include <cstdio>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/image/exr_io.h"
#include "engine/image/png_io.h"
#include "runtime/display/decomposer.h"

namespace mrfs::display {
namespace fs = std::filesystem;

FileSink::FileSink(fs::path folder, Layout layout, FileSinkOptions options)
    : folder_(std::move(folder)), layout_(std::move(layout)), options_(std::move(options)) {}

core::Status FileSink::present(const DisplayFrame& frame) {
  if (closed_) return core::make_error("display sink " + folder_.string() + " is closed");
  if (frame.panels.size() != frame.panel_D.size() || frame.panels.empty())
    return core::make_error("display frame " + std::to_string(frame.sequence) +
                            ": panel images and positions disagree");
  std::error_code ec;
  fs::create_directories(folder_, ec);
  if (ec) return core::make_error(folder_.string() + ": " + ec.message());
  char number[32];
  std::snprintf(number, sizeof number, "frame_%06lld", static_cast<long long>(frame.sequence));
  // One stream per eye writes <eye>_frame_N...; a single stream frame_N...
  const std::string stem = frame.eye.empty() ? number : frame.eye + "_" + number;
  nlohmann::ordered_json entry = {{"sequence", frame.sequence},
                                  {"t_ns", frame.t_ns},
                                  {"vergence_D", frame.vergence_D},
                                  {"gaze_state", frame.gaze_state},
                                  {"panel_D", frame.panel_D}};
  if (!frame.eye.empty()) entry["eye"] = frame.eye;
  if (frame.volume_clamped) entry["volume_clamped"] = true;
  auto keep = [&](const fs::path& p, const char* key) {
    written_.push_back(p);
    entry[key].push_back(p.filename().string());
  };
  if (options_.png)
    for (size_t k = 0; k < frame.panels.size(); ++k) {
      const fs::path p = folder_ / (stem + "_panel" + std::to_string(k) + ".png");
      if (auto s = image::write_png(p, frame.panels[k], image::PngEncoding::srgb); !s) return s;
      keep(p, "panels_png");
    }
  if (options_.exr) {
    image::FocalStack panels{frame.panels, frame.panel_D};
    const fs::path p = folder_ / (stem + "_panels.exr");
    if (auto s = image::write_exr_stack(p, panels, {{"mrfs_content", "display panels"}}); !s)
      return s;
    keep(p, "panels_exr");
  }
  PanelImages shown{frame.panels, frame.panel_D, {}};
  std::vector<std::pair<double, std::string>> views;
  for (double f : options_.perceived_focus_D) {
    char name[64];
    std::snprintf(name, sizeof name, "%s_perceived_%.2fD.png", stem.c_str(), f);
    views.emplace_back(f, name);
  }
  if (options_.perceive_at_vergence)
    views.emplace_back(frame.vergence_D, stem + "_perceived_vergence.png");
  for (const auto& [f, name] : views) {
    const fs::path p = folder_ / name;
    // write_png clamps: where the panels add up beyond 1 the view saturates.
    if (auto s = image::write_png(p, perceive(shown, layout_, f), image::PngEncoding::srgb); !s)
      return s;
    keep(p, "perceived_png");
  }
  index_ += (index_.empty() ? "" : ",\n") + entry.dump();
  return core::write_text_file_atomically(folder_ / "frames.json",
                                          "{\"frames\": [\n" + index_ + "\n]}\n");
}

core::Status FileSink::close() {
  closed_ = true;
  return core::ok_status();
}

}  // namespace mrfs::display
