// EXR frames and focal stacks (OpenEXR underneath).
#include "engine/image/exr_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto exr = mrfs::fuzz::as_file(data, size, "frame.exr");
  const mrfs::image::ExrLimits small{1l << 20, 16};  // a megapixel: fast runs, same code paths
  (void)mrfs::image::read_exr(exr, small);
  (void)mrfs::image::read_exr_stack(exr, small);
  return 0;
}
