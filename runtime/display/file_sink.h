// A display sink that writes every frame to a folder: per panel an sRGB PNG, all panels as one
// multi-part EXR (linear, focus_D = the panel's position), optionally what an eye focused at
// chosen distances would see, and frames.json indexing all of it (rewritten after every frame,
// atomically, so an interrupted run leaves a readable index of the frames written so far).
#pragma once

#include <filesystem>
#include <vector>

#include "runtime/display/display_sink.h"
#include "runtime/display/layout.h"

namespace mrfs::display {

struct FileSinkOptions {
  bool png = true;
  bool exr = true;
  std::vector<double> perceived_focus_D;  // simulated views: one PNG per distance and frame
  bool perceive_at_vergence = false;      // and one where the user looks (the frame's vergence)
};

class FileSink : public DisplaySink {
 public:
  // `layout` supplies the eye model for the perceived views.
  FileSink(std::filesystem::path folder, Layout layout, FileSinkOptions options = {});
  core::Status present(const DisplayFrame& frame) override;
  core::Status close() override;
  // Every file written so far, in order.
  const std::vector<std::filesystem::path>& written() const { return written_; }

 private:
  std::filesystem::path folder_;
  Layout layout_;
  FileSinkOptions options_;
  std::vector<std::filesystem::path> written_;
  std::string index_;  // JSON array body of frames.json
  bool closed_ = false;
};

}  // namespace mrfs::display
