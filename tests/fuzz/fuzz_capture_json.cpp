// capture.json of a capture folder that holds two real frames (frame_0000.exr and
// frame_0001.exr, so that the frames it lists can exist).
#include "runtime/rig/capture_folder.h"
#include "engine/image/exr_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto json = mrfs::fuzz::as_file(data, size, "capture.json");
  const auto folder = json.parent_path();
  static const bool frames_written = [&] {
    const mrfs::image::Image frame(8, 4, 1, 0.5f);
    return mrfs::image::write_exr(folder / "frame_0000.exr", frame) &&
           mrfs::image::write_exr(folder / "frame_0001.exr", frame);
  }();
  if (!frames_written) return 0;
  auto capture = mrfs::rig::load_capture(folder);
  if (capture && !capture.value().frames.empty())
    (void)mrfs::rig::read_capture_frame(capture.value(), 0);
  return 0;
}
