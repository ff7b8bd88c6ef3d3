// A capture source that films a "real-world" scene: a .mrscene whose content (moving glTF
// models, a textured backdrop; everything marked VirtualContent) is posed at each frame's
// exposure and rendered through the rig camera's thin lens, focused where the lens response
// model has the lens during that exposure (the mean over it). The result is a focal stack video
// with motion inside each stack, as a real rig records it.
//
// Alongside, the ground truth: each stack's focal images all rendered at one instant (the
// middle of the stack's last exposure, the frame the motion compensation aligns to) at the
// schedule's focus distances. Both use the accumulation-buffer renderer (the render stage's
// ground truth: a grid of views over the aperture), so the defocus is physically based. An
// exposure is rendered at its middle instant with the lens's mean power, or, with
// exposure_samples > 1, averaged over that many instants across it, each posed and focused
// where the lens is then (motion blur and the blur of a lens still moving).
#pragma once

#include <filesystem>
#include <memory>
#include <optional>

#include "engine/gpu/context.h"
#include "engine/image/image.h"
#include "runtime/rig/capture_source.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::rig {

struct SyntheticOptions {
  LensSchedule schedule;  // focus distances, rate, exposure, trigger phase, lens response
  int width = 0;          // 0: the eye's RigCamera resolution
  int height = 0;
  int accum_grid = 9;  // views per side over the aperture
  int exposure_samples = 1;
  bool ground_truth = true;
  double start_s = 0;  // scene time of frame 0's segment start
};

struct GroundTruth {
  uint64_t stack = 0;
  uint64_t first_frame = 0;  // frame index (since start) of the stack's first image
  int64_t timestamp_ns = 0;
  image::FocalStack images;  // linear RGB at schedule.focus_D
};

class SyntheticCapture final : public CaptureSource {
 public:
  static core::Result<std::unique_ptr<SyntheticCapture>> create(
      gpu::Context& ctx, const std::filesystem::path& scene_file, SyntheticOptions options);
  ~SyntheticCapture() override;

  std::string describe() const override;
  // Exposure and frame rate come from the schedule; only the defaults are accepted here.
  core::Status configure(const CaptureConfig& config) override;
  core::Status start() override;
  void stop() override;
  // Renders and returns the next frame (never waits: synthetic time does not pace).
  core::Result<std::optional<Frame>> next_frame(std::chrono::milliseconds timeout) override;
  StreamStatistics statistics() const override;

  // The ground truth of the stack the last frame completed, once (then nothing until the next).
  std::optional<GroundTruth> take_ground_truth();
  // What renders the frames, for the capture's metadata.
  std::string renderer_description() const;
  int width() const;
  int height() const;

 private:
  struct State;
  explicit SyntheticCapture(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace mrfs::rig
