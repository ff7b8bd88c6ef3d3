// `mrfs bench capture`: the capture path's throughput. Frames per second and dropped frames
// through Aravis's fake GigE Vision camera (served in-process on loopback, a real GVCP/GVSP
// stream) at the paper's 1024x602 and 30 Hz, recorded through the bounded disk queue as
// `mrfs record` does (frames dropped writing are counted), and the write and read throughput of
// stored frames, as float (how captures were stored before) and at the camera's 8 bits.
#pragma once

#include <filesystem>
#include <string>

#include "engine/core/result.h"

namespace mrfs::eval {

struct CaptureBenchOptions {
  int width = 1024;
  int height = 602;
  double fps = 30;
  int frames = 90;
  int exr_runs = 30;       // frames stored flat out per storage format
  size_t queue_frames = 16;  // as mrfs record
  std::filesystem::path json;  // also written here when set
};

core::Result<std::string> bench_capture(const CaptureBenchOptions& options);

}  // namespace mrfs::eval
