// The per-eye frame pipeline of the headset (DESIGN.md, "Data flow"): one object that `mrfs
// play`, `mrfs run` and the editor's preview all drive. For each eye and captured stack:
//
//   captured stack --motion--> J' at the instant of its last frame
//   gaze controller --> display volume (centre at the vergence), its focus distances f_i
//   virtual content --render + mix--> J_mr at f_i (occluded by the real depth, real blur over it)
//   J_mr --decompose--> panel images --sink--> panels (a window, files, nothing)
//
// The gaze runs before rendering because the volume it picks decides the focus distances the
// MR stack is rendered and mixed at (paper section 6). Every stage is a member that can be
// swapped: the tracker, the display sink, the display's lens, the scene (a new deploy), the
// mix function, and the motion method (per eye). Capture is not a member: sources block and
// run on their own threads (runtime/pipeline/capture_thread.h) and hand stacks in.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/image/image.h"
#include "engine/scene/assets.h"
#include "engine/scene/scene.h"
#include "runtime/display/decomposer.h"
#include "runtime/display/display_sink.h"
#include "runtime/display/eye_tracker.h"
#include "runtime/display/gaze.h"
#include "runtime/motion/compensator.h"
#include "runtime/pipeline/mixing.h"
#include "runtime/pipeline/mr_stack.h"
#include "runtime/rig/lens_driver.h"
#include "runtime/rig/stack_assembler.h"

namespace mrfs::pipeline {

// Wall time on the calling thread and GPU time (timestamp queries) of one stage for one frame.
struct StageTime {
  std::string stage;
  double ms = 0;
  double gpu_ms = 0;
};

struct FramePipelineSettings {
  int width_px = 256;  // processing size of every stage (the display's processing size)
  int height_px = 150;
  motion::FlowMethod motion = motion::FlowMethod::patchmatch;
  display::GazeControllerSettings gaze;
};

// What one eye's frame went through, for the sink, the stats and the editor's preview.
struct EyeFrame {
  scene::Eye eye = scene::Eye::left;
  uint64_t stack_index = 0;
  int64_t capture_t_ns = 0;    // host time the stack's last frame arrived
  image::FocalStack captured;  // J', compensated, at its own focus distances
  display::DisplayState display;
  MrStack mixed;  // J_mr at display.stack_focus_D
  display::PanelImages panels;
  std::vector<StageTime> stages;  // motion, render_mix, decompose (and sink once presented)
};

// The mix stage as one call: mix_mr_stack by default.
using MixFunction = std::function<core::Result<MrStack>(
    const MixPasses& passes, scene::Scene& scene, scene::AssetCache& assets, scene::Eye eye,
    const image::FocalStack& captured, std::span<const double> focus_D, int width, int height,
    const image::Image* capture_depth_m, const RealDepthMap* known_real)>;

class FramePipeline {
 public:
  // The scene's DisplayLayout (or the default layout, said in the log) at the settings' size.
  static core::Result<std::unique_ptr<FramePipeline>> create(gpu::Context& ctx,
                                                             scene::Scene scene,
                                                             const FramePipelineSettings& settings);

  // One eye's frame from a complete stack (frames in schedule order, any size: fitted to the
  // processing size here). `now_ns` is the loop's clock, which the tracker is asked at.
  // `restart_motion`: the stack does not follow the last one given for this eye (skipped
  // stacks), so the motion history is dropped first.
  core::Result<EyeFrame> process(scene::Eye eye, const rig::AssembledStack& stack, int64_t now_ns,
                                 bool restart_motion = false);
  // The stages after motion compensation, for a stack compensated already (play's one frame,
  // the editor's preview): gaze -> render and mix -> decompose. `depth_m`: the depth recorded
  // with the stack (or empty); `known_real`: this eye's real depth map at the processing size
  // when the caller has made it already (else null).
  core::Result<EyeFrame> process_compensated(scene::Eye eye, image::FocalStack captured,
                                             const image::Image& depth_m, int64_t now_ns,
                                             const RealDepthMap* known_real = nullptr);
  // Sends the frame's panels to the sink (if one is set), adding the sink's stage time.
  core::Status present(EyeFrame& frame, int64_t sequence);

  // Stages that can be swapped between frames.
  void set_tracker(std::unique_ptr<display::EyeTracker> tracker) { tracker_ = std::move(tracker); }
  void set_sink(std::unique_ptr<display::DisplaySink> sink) { sink_ = std::move(sink); }
  void set_display_lens(rig::LensDriver* lens) { display_lens_ = lens; }
  void set_mix(MixFunction mix) { mix_ = std::move(mix); }
  void set_motion(motion::FlowMethod method);
  // A new scene (a deploy): its layout must keep the panel count and size, else an error and
  // the old scene stays.
  core::Status set_scene(scene::Scene scene);

  const display::Layout& layout() const { return layout_; }
  const FramePipelineSettings& settings() const { return settings_; }
  const scene::Scene& scene() const { return scene_; }
  display::EyeTracker* tracker() const { return tracker_.get(); }
  display::DisplaySink* sink() const { return sink_.get(); }
  // Times the display's lens was commanded (the volume centre moved), and commands that failed
  // (the frame was then shown with the volume where the lens still was).
  int lens_commands() const { return lens_commands_; }
  int lens_errors() const { return lens_errors_; }

 private:
  struct Eye {
    std::unique_ptr<motion::MotionCompensator> compensator;
    std::unique_ptr<display::Decomposer> decomposer;
  };
  FramePipeline(gpu::Context& ctx, scene::Scene scene, FramePipelineSettings settings,
                display::Layout layout, Renderers renderers);
  // The eye's stages, made on first use; focal_images 0: the decomposer only (no motion).
  core::Result<Eye*> eye_stages(scene::Eye eye, size_t focal_images, bool restart_motion);
  core::Result<motion::CompensatedStack> compensate(Eye& stages, const rig::AssembledStack& stack,
                                                    StageTime& time);
  display::DisplayState gaze(int64_t now_ns);
  // Moves the display lens to the state's volume; if it fails, moves the volume back to where
  // the lens is.
  void place_volume(display::DisplayState& display);

  gpu::Context& ctx_;
  scene::Scene scene_;
  std::unique_ptr<scene::AssetCache> assets_;  // new per scene: paths resolve against it
  FramePipelineSettings settings_;
  display::Layout layout_;
  Renderers renderers_;
  std::unique_ptr<motion::MotionKernels> motion_kernels_;
  std::unique_ptr<display::EyeTracker> tracker_;
  display::GazeController controller_;
  std::unique_ptr<display::DisplaySink> sink_;
  rig::LensDriver* display_lens_ = nullptr;
  std::optional<double> lens_center_D_;
  int lens_commands_ = 0;
  int lens_errors_ = 0;
  std::string last_lens_error_;
  MixFunction mix_;
  Eye eyes_[2];
};

// The scene's DisplayLayout at width x height, or the default layout when it has none.
core::Result<display::Layout> pipeline_layout(scene::Scene& scene, int width, int height);

}  // namespace mrfs::pipeline
