#include "runtime/pipeline/display_run.h"

#include <algorithm>

#include <cmath>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/image/exr_io.h"
#include "runtime/display/decomposer.h"
#include "runtime/display/file_sink.h"
#include "runtime/display/gaze.h"
#include "runtime/pipeline/mr_stack.h"
#include "runtime/rig/capture_folder.h"

namespace mrfs::pipeline {
namespace fs = std::filesystem;
using core::make_error;

namespace {
// The input as a focal stack of RGB images at the layout's processing size.
core::Result<image::FocalStack> load_input(const fs::path& input, const display::Layout& l) {
  image::FocalStack stack;
  if (core::is_folder(input)) {
    auto capture = rig::load_capture(input);
    if (!capture) return capture.error();
    for (size_t i = 0; i < capture.value().frames.size(); ++i) {
      auto frame = rig::read_capture_frame(capture.value(), i);
      if (!frame) return frame.error();
      stack.images.push_back(frame.value());
      stack.focus_D.push_back(capture.value().frames[i].focus_D);
    }
  } else {
    auto read = image::read_exr_stack(input);
    if (!read) return read.error();
    stack = std::move(read.value());
  }
  if (stack.size() == 0) return make_error(input.string() + ": no focal images");
  return fit_stack(stack, l.processing_width_px, l.processing_height_px);
}

}  // namespace

core::Result<DisplayRunResult> run_display(gpu::Context& ctx, const DisplayRunOptions& o) {
  display::Layout layout;
  if (!o.layout.empty()) {
    auto l = display::load_layout(o.layout);
    if (!l) return l.error();
    layout = l.value();
  }
  if (o.solver) {
    auto s = display::solver_from_name(*o.solver);
    if (!s) return s.error();
    layout.solver = s.value();
  }
  if (o.iterations) layout.iterations = *o.iterations;
  if (auto s = display::validate(layout); !s) return s.error();

  std::unique_ptr<display::EyeTracker> tracker;
  int frames = o.frames;
  if (!o.gaze.empty()) {
    auto trace = display::RecordedGaze::load(o.gaze);
    if (!trace) return trace.error();
    core::log_info("display: " + trace.value()->describe() + ": " +
                   std::to_string(trace.value()->stats().used) + " samples used of " +
                   std::to_string(trace.value()->stats().rows));
    if (frames == 0) frames = 1 + int(trace.value()->duration_ns() * 1e-9 * o.fps);
    tracker = std::move(trace.value());
  } else if (o.vergence_D) {
    tracker = std::make_unique<display::FixedGaze>(*o.vergence_D);
    if (frames == 0) frames = 1;
  } else {
    return make_error("display: give a gaze trace (--gaze) or a vergence (--vergence)");
  }
  auto stack = load_input(o.input, layout);
  if (!stack) return stack.error();
  auto decomposer = display::Decomposer::create(ctx, layout);
  if (!decomposer) return decomposer.error();

  display::GazeController controller(layout);
  display::FileSinkOptions sink_options;
  sink_options.perceived_focus_D = o.perceive_D;
  sink_options.perceive_at_vergence = true;
  display::FileSink sink(o.out, layout, sink_options);
  nlohmann::ordered_json frames_json = nlohmann::ordered_json::array();
  // Where the user looks never stops the display: the volume stays inside the stack's range.
  const auto [far_D, near_D] =
      std::minmax_element(stack.value().focus_D.begin(), stack.value().focus_D.end());
  int clamped = 0;
  for (int f = 0; f < frames; ++f) {
    const int64_t t_ns = int64_t(std::llround(f * 1e9 / o.fps));
    const display::DisplayState state =
        display::keep_within(controller.update(*tracker, t_ns), *far_D, *near_D);
    clamped += state.clamped;
    decomposer.value()->set_center(state.layout.center_D);
    auto target = display::resample_stack(stack.value(), state.stack_focus_D);
    if (!target)
      return make_error(o.input.string() + ": frame " + std::to_string(f) + ": " +
                        target.error().message);
    auto panels = decomposer.value()->decompose(target.value());
    if (!panels) return panels.error();
    display::DisplayFrame frame{f,
                                t_ns,
                                state.measured_vergence_D,
                                display::gaze_state_name(state.state),
                                panels.value().panel_D,
                                panels.value().images,
                                "",
                                state.clamped};
    if (auto s = sink.present(frame); !s) return s.error();
    const auto& t = panels.value().timings;
    frames_json.push_back({{"sequence", f},
                           {"t_ns", t_ns},
                           {"vergence_D", state.measured_vergence_D},
                           {"gaze_state", display::gaze_state_name(state.state)},
                           {"center_D", state.layout.center_D},
                           {"volume_clamped", state.clamped},
                           {"precompute_ms", t.precompute_ms},
                           {"iteration_ms", t.iteration_ms()},
                           {"fourier_ms", t.fourier_ms}});
    core::log_info("display: frame " + std::to_string(f + 1) + "/" + std::to_string(frames) +
                   " vergence " + std::to_string(state.measured_vergence_D) + " D (" +
                   display::gaze_state_name(state.state) + ")");
  }
  if (auto s = sink.close(); !s) return s.error();
  DisplayRunResult r;
  r.frames = frames;
  r.files = sink.written();
  nlohmann::ordered_json doc = {
      {"input", o.input.string()},
      {"gaze", tracker->describe()},
      {"layout", nlohmann::ordered_json::parse(display::layout_to_json(layout))},
      {"device", ctx.device_name()},
      {"volume_clamped_frames", clamped},
      {"frames", frames_json}};
  r.summary_json = doc.dump(2) + "\n";
  const fs::path summary = o.out / "display.json";
  if (auto s = core::write_text_file_atomically(summary, r.summary_json); !s) return s.error();
  r.files.push_back(summary);
  return r;
}

}  // namespace mrfs::pipeline
