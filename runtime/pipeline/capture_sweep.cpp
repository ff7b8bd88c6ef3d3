#include "runtime/pipeline/capture_sweep.h"

#include <algorithm>
#include <cmath>

#include "engine/core/log.h"
#include "runtime/pipeline/mixing.h"

namespace mrfs::pipeline {
using core::make_error;

namespace {
// The depth stored with capture frame i, fitted to width x height; empty if it has none.
core::Result<image::Image> fitted_capture_depth(const rig::Capture& c, size_t i, int width,
                                                int height) {
  auto depth = rig::read_capture_depth(c, i);
  if (!depth) return depth.error();
  return depth.value().empty() ? image::Image() : fit_depth(depth.value(), width, height);
}

// Where focus_D is in foci (equal within 1e-6 D); foci.size() if it is not.
size_t index_of_focus(const std::vector<double>& foci, double focus_D) {
  return size_t(std::find_if(foci.begin(), foci.end(),
                             [&](double d) { return std::abs(d - focus_D) < 1e-6; }) -
                foci.begin());
}

}  // namespace

core::Result<CaptureSweep> capture_sweep(gpu::Context& ctx, const rig::Capture& c, size_t frame,
                                         std::optional<motion::FlowMethod> asked, int width,
                                         int height, const std::string& log_prefix) {
  std::vector<double> foci;
  for (const auto& f : c.frames)
    if (index_of_focus(foci, f.focus_D) == foci.size()) foci.push_back(f.focus_D);
  std::sort(foci.begin(), foci.end(), std::greater<>());
  const size_t F = foci.size(), n = c.frames.size();
  if (F < 2) {  // one focus distance: nothing to compensate across
    auto img = rig::read_capture_frame(c, frame);
    if (!img) return img.error();
    CaptureSweep out;
    out.stack = {{image::resize_cover(image::to_rgb(img.value()), width, height)}, foci};
    out.first = out.last = frame;
    auto depth = fitted_capture_depth(c, frame, width, height);
    if (!depth) return depth.error();
    out.depth_m = std::move(depth.value());
    return out;
  }
  CaptureSweep out;
  out.first = std::min(frame / F * F, n >= F ? n - F : 0);
  out.last = std::min(out.first + F, n) - 1;
  // A single sweep (an imported still stack) is shown as captured unless asked: it is usually
  // static, and long flow chains through its blurred images would only distort it.
  out.method = asked.value_or(n > F ? motion::FlowMethod::patchmatch : motion::FlowMethod::none);
  std::unique_ptr<motion::MotionKernels> kernels;
  if (out.method != motion::FlowMethod::none) {
    auto k = motion::MotionKernels::create(ctx);
    if (!k) return k.error();
    kernels = std::move(k.value());
  }
  motion::CompensatorOptions co;
  co.method = out.method;
  auto comp = motion::MotionCompensator::create(kernels.get(), F, co);
  if (!comp) return comp.error();
  std::optional<motion::CompensatedStack> result;
  const size_t feed_from = out.first >= F ? out.first - F : 0;
  for (size_t i = feed_from; i <= out.last; ++i) {
    auto img = rig::read_capture_frame(c, i);
    if (!img) return img.error();
    auto r = comp.value()->push(image::resize_cover(image::to_rgb(img.value()), width, height),
                                index_of_focus(foci, c.frames[i].focus_D), c.frames[i].focus_D);
    if (!r) return make_error("capture frame " + std::to_string(i) + ": " + r.error().message);
    if (out.method != motion::FlowMethod::none)
      core::log_info(log_prefix + ": motion compensation, capture frame " + std::to_string(i) + " of " +
                     std::to_string(feed_from) + ".." + std::to_string(out.last));
    result = std::move(r.value());
  }
  if (!result)
    return make_error("capture frames " + std::to_string(out.first) + ".." +
                      std::to_string(out.last) + " do not hold all " + std::to_string(F) +
                      " focus distances");
  out.stack = std::move(result->stack);
  out.timings = result->timings;
  auto depth = fitted_capture_depth(c, out.last, width, height);
  if (!depth) return depth.error();
  out.depth_m = std::move(depth.value());
  return out;
}

}  // namespace mrfs::pipeline
