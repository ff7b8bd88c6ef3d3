#include "runtime/motion/opencv_flow.h"

#include <cmath>
#include <cstring>

#include <opencv2/video.hpp>

namespace mrfs::motion {

namespace {

// Luma encoded like a camera's 8-bit output (sRGB), what the OpenCV flows are tuned for.
cv::Mat gray8(const image::Image& img) {
  const std::vector<float> y = luma(img);
  cv::Mat out(img.height, img.width, CV_8UC1);
  for (size_t i = 0; i < y.size(); ++i) {
    const float v = std::clamp(y[i], 0.0f, 1.0f);
    const float s = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
    out.data[i] = uint8_t(std::lround(s * 255.0f));
  }
  return out;
}

}  // namespace

core::Result<FlowField> opencv_flow(const image::Image& a, const image::Image& b,
                                    OpenCvFlow method) {
  if (auto s = check_pair(a, b, method == OpenCvFlow::dis ? "DIS flow" : "Farneback flow"); !s)
    return s.error();
  const cv::Mat ga = gray8(a), gb = gray8(b);
  cv::Mat flow;
  if (method == OpenCvFlow::dis) {
    auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    dis->calc(ga, gb, flow);
  } else {
    cv::calcOpticalFlowFarneback(ga, gb, flow, 0.5, 4, 15, 3, 5, 1.1, 0);
  }
  FlowField out(a.width, a.height, 2);
  for (int y = 0; y < a.height; ++y)
    std::memcpy(&out.pixels[size_t(y) * a.width * 2], flow.ptr<float>(y),
                size_t(a.width) * 2 * sizeof(float));
  return out;
}

}  // namespace mrfs::motion
