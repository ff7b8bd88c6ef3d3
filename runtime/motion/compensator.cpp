#include "runtime/motion/compensator.h"

#include <chrono>

#include "runtime/motion/opencv_flow.h"

namespace mrfs::motion {

using core::make_error;

const char* flow_method_name(FlowMethod m) {
  switch (m) {
    case FlowMethod::none:
      return "none";
    case FlowMethod::patchmatch:
      return "patchmatch";
    case FlowMethod::dis:
      return "dis";
    case FlowMethod::farneback:
      return "farneback";
  }
  return "none";
}

core::Result<FlowMethod> parse_flow_method(const std::string& name) {
  for (FlowMethod m :
       {FlowMethod::none, FlowMethod::patchmatch, FlowMethod::dis, FlowMethod::farneback})
    if (name == flow_method_name(m)) return m;
  return make_error("flow method '" + name + "': not none, patchmatch, dis or farneback");
}

core::Result<std::unique_ptr<MotionCompensator>> MotionCompensator::create(
    MotionKernels* kernels, size_t focal_images, CompensatorOptions options) {
  if (focal_images < 2) return make_error("motion compensation needs at least 2 focal images");
  if (options.method != FlowMethod::none && !kernels)
    return make_error("motion compensation: the GPU kernels are needed for remapping");
  if (auto s = validate(options.patchmatch); !s) return s.error();
  return std::unique_ptr<MotionCompensator>(
      new MotionCompensator(kernels, focal_images, std::move(options)));
}

core::Result<FlowField> MotionCompensator::flow(const image::Image& a, const image::Image& b,
                                                MotionTimings& t) {
  ++t.flows;
  if (options_.method == FlowMethod::patchmatch) {
    double ms = 0;
    auto f = kernels_->patchmatch(a, b, options_.patchmatch, &ms);
    t.flow_ms += ms;
    return f;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto f = opencv_flow(
      a, b, options_.method == FlowMethod::dis ? OpenCvFlow::dis : OpenCvFlow::farneback);
  t.flow_ms +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

core::Result<std::optional<CompensatedStack>> MotionCompensator::push(const image::Image& frame,
                                                                      size_t focus_index,
                                                                      double focus_D) {
  if (focus_index >= focal_images_)
    return make_error("motion compensation: focus index " + std::to_string(focus_index) + " of a " +
                      std::to_string(focal_images_) + "-image stack");
  if (auto s = check_image(frame, "motion compensation"); !s) return s.error();
  if (!history_.empty() &&
      (frame.width != history_.back().image.width || frame.height != history_.back().image.height))
    return make_error("motion compensation: frame of " + std::to_string(frame.width) + "x" +
                      std::to_string(frame.height) + " after frames of " +
                      std::to_string(history_.back().image.width) + "x" +
                      std::to_string(history_.back().image.height));
  MotionTimings timings;
  Entry current{image::to_rgb(frame), focus_index, focus_D, {}};
  const int window = int(2 * focal_images_ - 1);
  const int n = int(history_.size());
  auto older = [&](int age) -> Entry& { return history_[size_t(n - age)]; };

  if (options_.method != FlowMethod::none && n > 0) {
    // The two computed flows: to the predecessor, and to the last image of the same focus.
    auto pred = flow(current.image, older(1).image, timings);
    if (!pred) return pred.error();
    current.to_older[1] = {std::move(pred.value()), 1};
    int same = 0;
    for (int age = 1; age <= n; ++age)
      if (older(age).focus == focus_index) {
        same = age;
        break;
      }
    // Beyond the window's reach (the nearest and farthest focus of alternating sweeps, whose
    // last same-focus image lies a whole sweep back) no chain would ever use it.
    if (options_.same_focus_flow && same > 1 && same <= window - 1) {
      auto f = flow(current.image, older(same).image, timings);
      if (!f) return f.error();
      current.to_older[same] = {std::move(f.value()), 1};
    }
    // The latest image of every other focus: through the predecessor or the same-focus image,
    // whichever chain is shorter (same focus on ties: no focus change across that link). Only
    // these are needed, now and later: an image that is the latest of its focus at a later
    // frame is one now too (or is this frame), so every later chain finds its links stored.
    std::vector<bool> seen(focal_images_, false);
    seen[focus_index] = true;
    for (int age = 1; age <= std::min(n, window - 1); ++age) {
      if (seen[older(age).focus]) continue;
      seen[older(age).focus] = true;
      if (current.to_older.count(age)) continue;
      const Link* best_first = nullptr;
      const Link* best_rest = nullptr;
      int best_links = 1 << 30;
      for (int via : {same, 1}) {
        if (via <= 0 || via >= age || !current.to_older.count(via)) continue;
        const auto rest = older(via).to_older.find(age - via);
        if (rest == older(via).to_older.end()) continue;
        const int links = 1 + rest->second.links;
        if (links < best_links) {
          best_links = links;
          best_first = &current.to_older[via];
          best_rest = &rest->second;
        }
      }
      if (!best_first) continue;
      double ms = 0;
      auto f = kernels_->concatenate(best_first->flow, best_rest->flow, &ms);
      if (!f) return f.error();
      timings.concat_ms += ms;
      ++timings.concatenations;
      current.to_older[age] = {std::move(f.value()), best_links};
    }
  }

  history_.push_back(std::move(current));
  while (int(history_.size()) > window) history_.pop_front();

  // The latest image of every focus, remapped into the current geometry.
  const int m = int(history_.size());
  std::vector<int> latest(focal_images_, -1);  // age of each focus's latest image
  for (int age = 0; age < m; ++age) {
    const Entry& e = history_[size_t(m - 1 - age)];
    if (latest[e.focus] < 0) latest[e.focus] = age;
  }
  for (int age : latest)
    if (age < 0) return std::optional<CompensatedStack>{};
  const Entry& now = history_.back();
  CompensatedStack out;
  out.stack.images.resize(focal_images_);
  out.stack.focus_D.resize(focal_images_);
  out.valid.resize(focal_images_);
  out.age = latest;
  for (size_t j = 0; j < focal_images_; ++j) {
    const Entry& e = history_[size_t(m - 1 - latest[j])];
    out.stack.focus_D[j] = e.focus_D;
    const auto link = now.to_older.find(latest[j]);
    if (latest[j] == 0 || options_.method == FlowMethod::none || link == now.to_older.end()) {
      out.stack.images[j] = e.image;
      out.valid[j] = image::Image(e.image.width, e.image.height, 1, 1.0f);
      continue;
    }
    double ms = 0;
    auto r = kernels_->remap(e.image, link->second.flow, &ms);
    if (!r) return r.error();
    out.timings.remap_ms += ms;
    out.stack.images[j] = image::to_rgb(r.value());
    out.valid[j] = image::Image(e.image.width, e.image.height, 1);
    for (size_t p = 0; p < out.valid[j].pixels.size(); ++p)
      out.valid[j].pixels[p] = r.value().pixels[p * 4 + 3];
  }
  out.timings.flow_ms = timings.flow_ms;
  out.timings.concat_ms = timings.concat_ms;
  out.timings.flows = timings.flows;
  out.timings.concatenations = timings.concatenations;
  return std::optional<CompensatedStack>(std::move(out));
}

}  // namespace mrfs::motion
