// A Pupil Capture gaze datum (msgpack, from the network), decoded as the live tracker does,
// and its vergence when it holds both eyes' rays.
#include <string_view>

#include "runtime/display/gaze.h"
#include "runtime/display/pupil_network.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto d = mrfs::display::decode_pupil_gaze(
      std::string_view(reinterpret_cast<const char*>(data), size));
  if (d.rays) {
    const double* g = d.rays->data();
    (void)mrfs::display::vergence_from_rays_D(g, g + 3, g + 6, g + 9);
  }
  return 0;
}
