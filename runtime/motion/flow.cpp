#include "runtime/motion/flow.h"

#include <cmath>

namespace mrfs::motion {

core::Status check_image(const image::Image& img, const std::string& what) {
  if (img.empty()) return core::make_error(what + ": an image is empty");
  for (float v : img.pixels)
    if (!std::isfinite(v)) return core::make_error(what + ": NaN or infinite pixels");
  return core::ok_status();
}

core::Status check_pair(const image::Image& a, const image::Image& b, const std::string& what) {
  if (a.empty() || b.empty()) return core::make_error(what + ": an image is empty");
  if (a.width != b.width || a.height != b.height)
    return core::make_error(what + ": images of different sizes (" + std::to_string(a.width) + "x" +
                            std::to_string(a.height) + " and " + std::to_string(b.width) + "x" +
                            std::to_string(b.height) + ")");
  if (auto s = check_image(a, what); !s) return s;
  return check_image(b, what);
}

std::vector<float> luma(const image::Image& img) {
  const size_t n = size_t(img.width) * img.height;
  std::vector<float> out(n);
  for (size_t i = 0; i < n; ++i) {
    const float* p = &img.pixels[i * img.channels];
    out[i] = img.channels >= 3 ? 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2] : p[0];
  }
  return out;
}

}  // namespace mrfs::motion
