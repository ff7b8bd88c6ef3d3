#include "runtime/motion/opencv_flow.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <opencv2/video.hpp>

namespace mrfs::motion {

namespace {

// Luma encoded like a camera's 8-bit output (sRGB), what the OpenCV flows are tuned for.
cv::Mat gray8(const image::Image& img) {
  const std::vector<float> y = luma(img);
  cv::Mat out(img.height, img.width, CV_8UC1);
  for (size_t i = 0; i < y.size(); ++i) out.data[i] = image::linear_to_srgb8(y[i]);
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

// out(p) = src(A p), bilinear, edges clamped.
image::Image warp_affine(const image::Image& src, const motion::Affine& a) {
  image::Image out(src.width, src.height, src.channels);
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) {
      const double sx = a[0] * x + a[1] * y + a[2], sy = a[3] * x + a[4] * y + a[5];
      const double fx = std::clamp(sx, 0.0, double(src.width - 1));
      const double fy = std::clamp(sy, 0.0, double(src.height - 1));
      const int x0 = int(fx), y0 = int(fy);
      const int x1 = std::min(x0 + 1, src.width - 1), y1 = std::min(y0 + 1, src.height - 1);
      const float ax = float(fx - x0), ay = float(fy - y0);
      for (int ch = 0; ch < src.channels; ++ch) {
        const float top = src.at(x0, y0, ch) * (1 - ax) + src.at(x1, y0, ch) * ax;
        const float bottom = src.at(x0, y1, ch) * (1 - ax) + src.at(x1, y1, ch) * ax;
        out.at(x, y, ch) = top * (1 - ay) + bottom * ay;
      }
    }
  return out;
}

core::Result<Affine> register_affine(const image::Image& moving, const image::Image& reference) {
  if (auto s = check_pair(moving, reference, "affine registration"); !s) return s.error();
  std::vector<float> ym = luma(moving), yr = luma(reference);
  const cv::Mat m(moving.height, moving.width, CV_32FC1, ym.data());
  const cv::Mat r(reference.height, reference.width, CV_32FC1, yr.data());
  cv::Mat warp = cv::Mat::eye(2, 3, CV_32F);
  try {
    cv::findTransformECC(
        r, m, warp, cv::MOTION_AFFINE,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-6), cv::noArray(),
        5);
  } catch (const cv::Exception& e) {
    return core::make_error(std::string("affine registration did not converge: ") + e.what());
  }
  Affine a;
  for (int i = 0; i < 6; ++i) a[size_t(i)] = warp.at<float>(i / 3, i % 3);
  return a;
}

}  // namespace mrfs::motion
