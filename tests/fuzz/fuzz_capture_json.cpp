// capture.json of a capture folder that holds two real frames (frame_0000.exr, float RGB, and
// frame_0001.exr, 8-bit sRGB codes in one channel, so that the frames it lists can exist and
// be decoded by whatever "samples" it claims).
#include "runtime/rig/capture_folder.h"
#include "engine/image/exr_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto json = mrfs::fuzz::as_file(data, size, "capture.json");
  const auto folder = json.parent_path();
  static const bool frames_written = [&] {
    mrfs::rig::Capture codes;
    codes.folder = folder;
    codes.samples = {8, mrfs::image::Transfer::srgb};
    mrfs::rig::CaptureFrame second;
    second.file = "frame_0001.exr";
    return mrfs::image::write_exr(folder / "frame_0000.exr", mrfs::image::Image(8, 4, 3, 0.5f)) &&
           mrfs::rig::write_capture_frame(codes, second, mrfs::image::Image(8, 4, 3, 0.2f), {}, {});
  }();
  if (!frames_written) return 0;
  auto capture = mrfs::rig::load_capture(folder);
  if (capture)
    for (size_t i = 0; i < capture.value().frames.size(); ++i)
      (void)mrfs::rig::read_capture_frame(capture.value(), i);
  return 0;
}
