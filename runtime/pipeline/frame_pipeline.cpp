#include "runtime/pipeline/frame_pipeline.h"

#include <algorithm>
#include <chrono>

#include "engine/core/log.h"
#include "runtime/display/layout.h"

namespace mrfs::pipeline {
using core::make_error;

namespace {
double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}
}  // namespace

core::Result<display::Layout> pipeline_layout(scene::Scene& scene, int width, int height) {
  auto from_scene = scene_display_layout(scene);
  if (!from_scene) return from_scene.error();
  display::Layout layout = from_scene.value().value_or(display::Layout{});
  layout.processing_width_px = width;
  layout.processing_height_px = height;
  if (auto s = display::validate(layout); !s) return s.error();
  return layout;
}

FramePipeline::FramePipeline(gpu::Context& ctx, scene::Scene scene,
                             FramePipelineSettings settings, display::Layout layout,
                             Renderers renderers)
    : ctx_(ctx),
      scene_(std::move(scene)),
      assets_(std::make_unique<scene::AssetCache>()),
      settings_(std::move(settings)),
      layout_(std::move(layout)),
      renderers_(std::move(renderers)),
      controller_(layout_, settings_.gaze),
      mix_(mix_mr_stack) {}

core::Result<std::unique_ptr<FramePipeline>> FramePipeline::create(
    gpu::Context& ctx, scene::Scene scene, const FramePipelineSettings& settings) {
  if (settings.width_px < 8 || settings.height_px < 8)
    return make_error("frame pipeline: processing size " + std::to_string(settings.width_px) +
                      "x" + std::to_string(settings.height_px) + " is below 8x8");
  auto layout = pipeline_layout(scene, settings.width_px, settings.height_px);
  if (!layout) return layout.error();
  auto renderers = make_renderers(ctx);
  if (!renderers) return renderers.error();
  return std::unique_ptr<FramePipeline>(new FramePipeline(
      ctx, std::move(scene), settings, std::move(layout.value()), std::move(renderers.value())));
}

void FramePipeline::set_motion(motion::FlowMethod method) {
  settings_.motion = method;
  for (Eye& e : eyes_) e.compensator.reset();
}

core::Status FramePipeline::set_scene(scene::Scene scene) {
  auto layout = pipeline_layout(scene, settings_.width_px, settings_.height_px);
  if (!layout) return layout.error();
  if (layout.value().panels != layout_.panels)
    return make_error("the new scene's display has " + std::to_string(layout.value().panels) +
                      " panels, the running one " + std::to_string(layout_.panels));
  scene_ = std::move(scene);
  assets_ = std::make_unique<scene::AssetCache>();
  layout_ = layout.value();
  controller_ = display::GazeController(layout_, settings_.gaze);
  for (Eye& e : eyes_) e.decomposer.reset();  // the new layout's kernels
  return core::ok_status();
}

core::Result<FramePipeline::Eye*> FramePipeline::eye_stages(scene::Eye eye, size_t focal_images,
                                                            bool restart_motion) {
  Eye& e = eyes_[eye == scene::Eye::left ? 0 : 1];
  if (restart_motion) e.compensator.reset();
  if (!e.compensator && focal_images > 0) {
    if (settings_.motion != motion::FlowMethod::none && !motion_kernels_) {
      auto k = motion::MotionKernels::create(ctx_);
      if (!k) return k.error();
      motion_kernels_ = std::move(k.value());
    }
    motion::CompensatorOptions co;
    co.method = settings_.motion;
    auto c = motion::MotionCompensator::create(motion_kernels_.get(), focal_images, co);
    if (!c) return c.error();
    e.compensator = std::move(c.value());
  }
  if (!e.decomposer) {
    auto d = display::Decomposer::create(ctx_, layout_);
    if (!d) return make_error("display: " + d.error().message);
    e.decomposer = std::move(d.value());
  }
  return &e;
}

core::Result<motion::CompensatedStack> FramePipeline::compensate(Eye& stages,
                                                                 const rig::AssembledStack& stack,
                                                                 StageTime& time) {
  const auto start = std::chrono::steady_clock::now();
  std::optional<motion::CompensatedStack> result;
  for (size_t i : stack.capture_order) {
    const rig::Frame& f = stack.frames[i];
    const image::Image fitted =
        image::resize_cover_rgb(f.image, settings_.width_px, settings_.height_px);
    auto r = stages.compensator->push(fitted, i, f.focus_D);
    if (!r) return make_error("frame " + std::to_string(f.sequence) + ": " + r.error().message);
    if (r.value()) {
      const motion::MotionTimings& t = r.value()->timings;
      time.gpu_ms += (settings_.motion == motion::FlowMethod::patchmatch ? t.flow_ms : 0) +
                     t.concat_ms + t.remap_ms;
      result = std::move(r.value());
    }
  }
  time.ms = ms_since(start);
  if (!result) return make_error("stack " + std::to_string(stack.index) + " is not complete");
  return std::move(*result);
}

void FramePipeline::place_volume(display::DisplayState& display) {
  // The display's FTL places the volume: commanded only when the centre moves.
  const core::Status s = display_lens_->set_focal_power(display.layout.center_D);
  if (s) {
    lens_center_D_ = display.layout.center_D;
    ++lens_commands_;
    last_lens_error_.clear();
    return;
  }
  // A display being looked through does not stop for its lens: the panels are decomposed for
  // the volume where the lens still is (if it was ever placed), and the lens is tried again
  // next frame. Each new error is logged once.
  ++lens_errors_;
  if (s.error().message != last_lens_error_)
    core::log_warning("display lens: " + s.error().message +
                      (lens_center_D_ ? "; the volume stays at " + std::to_string(*lens_center_D_) + " D"
                                      : std::string("; the lens was never placed")) +
                      ", retried every frame");
  last_lens_error_ = s.error().message;
  if (!lens_center_D_) return;
  display::Layout at_lens = display.layout;
  at_lens.center_D = *lens_center_D_;
  display::set_layout(display, at_lens);
}

display::DisplayState FramePipeline::gaze(int64_t now_ns) {
  if (!tracker_) {  // no tracker: the layout's own volume, as a fallback would place it
    display::DisplayState s;
    s.measured_vergence_D = layout_.center_D;
    display::set_layout(s, layout_);
    return s;
  }
  return controller_.update(*tracker_, now_ns);
}

core::Result<EyeFrame> FramePipeline::process(scene::Eye eye, const rig::AssembledStack& stack,
                                              int64_t now_ns, bool restart_motion) {
  if (stack.frames.empty()) return make_error("stack " + std::to_string(stack.index) + " is empty");
  auto stages = eye_stages(eye, stack.frames.size(), restart_motion);
  if (!stages) return stages.error();
  StageTime motion_time{"motion"};
  auto compensated = compensate(*stages.value(), stack, motion_time);
  if (!compensated) return compensated.error();
  const rig::Frame& last = stack.frames[stack.capture_order.back()];
  const image::Image depth_m =
      last.depth_m.empty() ? image::Image()
                           : fit_depth(last.depth_m, settings_.width_px, settings_.height_px);
  auto out = process_compensated(eye, std::move(compensated.value().stack), depth_m, now_ns);
  if (!out) return out.error();
  out.value().stack_index = stack.index;
  out.value().capture_t_ns = last.host_time_ns;
  out.value().stages.insert(out.value().stages.begin(), motion_time);
  return out;
}

core::Result<EyeFrame> FramePipeline::process_compensated(scene::Eye eye,
                                                          image::FocalStack captured,
                                                          const image::Image& depth_m,
                                                          int64_t now_ns,
                                                          const RealDepthMap* known_real) {
  if (captured.images.empty()) return make_error("the captured stack is empty");
  auto stages = eye_stages(eye, 0, false);  // no motion stage: the decomposer only
  if (!stages) return stages.error();
  EyeFrame out;
  out.eye = eye;
  out.captured = std::move(captured);

  out.display = gaze(now_ns);
  const auto [far_D, near_D] =
      std::minmax_element(out.captured.focus_D.begin(), out.captured.focus_D.end());
  out.display = display::keep_within(out.display, *far_D, *near_D);
  if (display_lens_ && lens_center_D_ != out.display.layout.center_D) place_volume(out.display);
  display::Decomposer& decomposer = *stages.value()->decomposer;
  decomposer.set_center(out.display.layout.center_D);

  auto start = std::chrono::steady_clock::now();
  auto mixed = mix_(renderers_.passes(), scene_, *assets_, eye, out.captured,
                    out.display.stack_focus_D, settings_.width_px, settings_.height_px,
                    depth_m.empty() ? nullptr : &depth_m, known_real);
  if (!mixed) return make_error("mix: " + mixed.error().message);
  out.mixed = std::move(mixed.value());
  out.stages.push_back(
      {"render_mix", ms_since(start),
       out.mixed.real.gpu_ms + out.mixed.render_gpu_ms + out.mixed.mix_gpu_ms});

  start = std::chrono::steady_clock::now();
  auto panels = decomposer.decompose(out.mixed.stack);
  if (!panels) return make_error("decompose: " + panels.error().message);
  out.panels = std::move(panels.value());
  out.stages.push_back({"decompose", ms_since(start),
                        out.panels.timings.precompute_ms + out.panels.timings.iterations_ms});
  return out;
}

core::Status FramePipeline::present(EyeFrame& frame, int64_t sequence) {
  if (!sink_) return core::ok_status();
  const auto start = std::chrono::steady_clock::now();
  display::DisplayFrame shown{sequence,
                              frame.capture_t_ns,
                              frame.display.measured_vergence_D,
                              display::gaze_state_name(frame.display.state),
                              frame.panels.panel_D,
                              frame.panels.images,
                              scene::eye_name(frame.eye),
                              frame.display.clamped};
  if (auto s = sink_->present(shown); !s) return s;
  frame.stages.push_back({"sink", ms_since(start), 0});
  return core::ok_status();
}

}  // namespace mrfs::pipeline
