// The frame pipeline (one eye's frame through every stage) and the capture thread's bounded
// queue.
#include <future>
#include <thread>

#include <gtest/gtest.h>

#include "engine/scene/scene_file.h"
#include "runtime/display/gaze.h"
#include "runtime/pipeline/capture_thread.h"
#include "runtime/pipeline/frame_pipeline.h"
#include "runtime/rig/simulated_lens.h"
#include "tests/support/test_support.h"

namespace mrfs {
namespace {
namespace fs = std::filesystem;

// A source that hands out `frames` frames as fast as asked (focus by the schedule), then
// fulfils `drained` and fails: by then every stack it completed is in the queue.
class CountingSource : public rig::CaptureSource {
 public:
  CountingSource(rig::LensSchedule schedule, int frames, std::promise<void>& drained)
      : schedule_(std::move(schedule)), frames_(frames), drained_(drained) {}
  std::string describe() const override { return "counting"; }
  core::Status configure(const rig::CaptureConfig&) override { return core::ok_status(); }
  core::Status start() override { return core::ok_status(); }
  void stop() override {}
  core::Result<std::optional<rig::Frame>> next_frame(std::chrono::milliseconds) override {
    if (next_ == frames_) {
      drained_.set_value();
      ++next_;
    }
    if (next_ > frames_) return core::make_error("counting: no more frames");
    rig::Frame f;
    f.sequence = uint64_t(next_);
    f.focus_D = rig::frame_focus_D(schedule_, f.sequence);
    f.image = image::Image(16, 10, 3, float(next_) / float(frames_));
    ++next_;
    return std::optional<rig::Frame>(std::move(f));
  }
  rig::StreamStatistics statistics() const override { return {}; }

 private:
  rig::LensSchedule schedule_;
  int frames_, next_ = 0;
  std::promise<void>& drained_;
};

rig::LensSchedule two_focus_schedule() {
  rig::LensSchedule s;
  s.focus_D = {2.0, 0.5};
  s.order = rig::SweepOrder::sawtooth;
  return s;
}

TEST(CaptureThread, KeepsTheNewestStacksAndCountsTheOnesThatGaveWay) {
  std::promise<void> drained;
  pipeline::OpenedSource source;
  source.schedule = two_focus_schedule();
  source.source = std::make_unique<CountingSource>(source.schedule, 10, drained);  // 5 stacks
  pipeline::CaptureThread thread(std::move(source), 8, 5, /*free_running=*/true, /*capacity=*/2);
  ASSERT_TRUE(thread.start());
  drained.get_future().wait();  // stacks 0..4 captured; 3 gave way in a queue of 2
  auto newest = thread.take_newest(std::chrono::milliseconds(1000));
  ASSERT_TRUE(newest.has_value());
  EXPECT_EQ(newest->stack.index, 4u);
  EXPECT_EQ(thread.stacks(), 5u);
  EXPECT_EQ(thread.dropped_stacks(), 4u);  // 3 pushed out, stack 3 skipped by take_newest
  ASSERT_EQ(newest->stack.frames.size(), 2u);
  EXPECT_EQ(newest->stack.frames[0].image.width, 8);  // fitted to the processing size
  EXPECT_EQ(newest->stack.frames[0].image.height, 5);
  EXPECT_DOUBLE_EQ(newest->stack.frames[0].focus_D, 2.0);
  thread.stop();
  EXPECT_TRUE(thread.finished());
  ASSERT_TRUE(thread.error().has_value());
  EXPECT_NE(thread.error()->message.find("no more frames"), std::string::npos);
  EXPECT_FALSE(thread.take_newest(std::chrono::milliseconds(0)).has_value());
}

TEST(CaptureThread, AnUnpacedSourceIsCapturedOneStackAheadOfTheLoopAndNeverDropped) {
  std::promise<void> drained;
  pipeline::OpenedSource source;
  source.schedule = two_focus_schedule();
  source.source = std::make_unique<CountingSource>(source.schedule, 10, drained);  // 5 stacks
  pipeline::CaptureThread thread(std::move(source), 8, 5, /*free_running=*/false);
  ASSERT_TRUE(thread.start());
  for (uint64_t k = 0; k < 3; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the loop is busy
    EXPECT_EQ(thread.stacks(), k + 1);  // one ready, no more made
    auto s = thread.take_newest(std::chrono::milliseconds(1000));
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->stack.index, k);
  }
  EXPECT_EQ(thread.dropped_stacks(), 0u);
  thread.stop();
}

TEST(CaptureThread, SerialModeCapturesOnTheCallersThread) {
  std::promise<void> drained;
  pipeline::OpenedSource source;
  source.schedule = two_focus_schedule();
  source.source = std::make_unique<CountingSource>(source.schedule, 4, drained);
  pipeline::CaptureThread thread(std::move(source), 8, 5);
  ASSERT_TRUE(thread.start(/*threaded=*/false));
  for (uint64_t k = 0; k < 2; ++k) {
    auto s = thread.take_newest(std::chrono::milliseconds(0));
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->stack.index, k);  // nothing is skipped: each stack when asked
  }
  EXPECT_FALSE(thread.take_newest(std::chrono::milliseconds(0)).has_value());
  EXPECT_TRUE(thread.finished());
  EXPECT_EQ(thread.dropped_stacks(), 0u);
}

// A sink that keeps what it is shown.
class KeepingSink : public display::DisplaySink {
 public:
  explicit KeepingSink(std::vector<display::DisplayFrame>& kept) : kept_(kept) {}
  core::Status present(const display::DisplayFrame& f) override {
    kept_.push_back(f);
    return core::ok_status();
  }
  core::Status close() override { return core::ok_status(); }

 private:
  std::vector<display::DisplayFrame>& kept_;
};

// Three focal images of a gradient, blurrier the farther from 1.75 D.
rig::AssembledStack gradient_stack(int w, int h) {
  rig::AssembledStack stack;
  const double foci[] = {3.0, 1.75, 0.5};
  for (size_t i = 0; i < 3; ++i) {
    rig::Frame f;
    f.sequence = i;
    f.focus_D = foci[i];
    f.image = image::Image(w, h, 3);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c)
          f.image.at(x, y, c) = float(x) / float(w) * (0.5f + 0.2f * float(i)) + 0.1f * float(c);
    stack.frames.push_back(std::move(f));
    stack.capture_order.push_back(i);
  }
  return stack;
}

TEST(FramePipeline, RunsEveryStageAtTheGazeVolumeAndMatchesTheStagesCalledOneByOne) {
  gpu::Context& ctx = test::gpu_context();
  auto sc = scene::load_scene(test::source_dir() / "content/demo/desk.mrscene");
  ASSERT_TRUE(sc) << sc.error().message;
  pipeline::FramePipelineSettings settings;
  settings.width_px = 64;
  settings.height_px = 38;
  settings.motion = motion::FlowMethod::none;
  auto made = pipeline::FramePipeline::create(ctx, std::move(sc.value()), settings);
  ASSERT_TRUE(made) << made.error().message;
  pipeline::FramePipeline& p = *made.value();
  p.set_tracker(std::make_unique<display::FixedGaze>(2.0));
  std::vector<display::DisplayFrame> shown;
  p.set_sink(std::make_unique<KeepingSink>(shown));
  int mixes = 0;
  p.set_mix([&](auto&&... args) {
    ++mixes;  // the mix stage is one call, swapped here
    return pipeline::mix_mr_stack(args...);
  });
  double t = 0;
  rig::SimulatedLens lens({}, [&] { return t; });
  p.set_display_lens(&lens);

  const rig::AssembledStack stack = gradient_stack(80, 50);  // fitted to 64x38 inside
  auto frame = p.process(scene::Eye::left, stack, 0);
  ASSERT_TRUE(frame) << frame.error().message;
  const pipeline::EyeFrame& f = frame.value();
  EXPECT_EQ(mixes, 1);
  EXPECT_DOUBLE_EQ(f.display.layout.center_D, 2.0);
  EXPECT_EQ(f.display.state, display::GazeState::tracking);
  EXPECT_EQ(f.mixed.stack.focus_D, display::stack_focus_D(f.display.layout));
  ASSERT_EQ(int(f.panels.images.size()), p.layout().panels);
  EXPECT_EQ(f.panels.images[0].width, 64);
  EXPECT_EQ(f.panels.images[0].height, 38);
  std::vector<std::string> names;
  for (const auto& s : f.stages) names.push_back(s.stage);
  EXPECT_EQ(names, (std::vector<std::string>{"motion", "render_mix", "decompose"}));
  EXPECT_EQ(p.lens_commands(), 1);

  // The same stages called one by one give the same panels.
  auto renderers = pipeline::make_renderers(ctx);
  ASSERT_TRUE(renderers);
  scene::AssetCache assets;
  auto sc2 = scene::load_scene(test::source_dir() / "content/demo/desk.mrscene");
  ASSERT_TRUE(sc2);
  image::FocalStack captured;
  for (const auto& fr : stack.frames) {
    captured.images.push_back(image::to_rgb(image::resize_cover(fr.image, 64, 38)));
    captured.focus_D.push_back(fr.focus_D);
  }
  auto mixed = pipeline::mix_mr_stack(renderers.value().passes(), sc2.value(), assets,
                                      scene::Eye::left, captured, f.display.stack_focus_D, 64, 38);
  ASSERT_TRUE(mixed) << mixed.error().message;
  display::Layout layout = f.display.layout;
  auto decomposer = display::Decomposer::create(ctx, layout);
  ASSERT_TRUE(decomposer);
  auto panels = decomposer.value()->decompose(mixed.value().stack);
  ASSERT_TRUE(panels);
  for (size_t k = 0; k < panels.value().images.size(); ++k)
    EXPECT_EQ(panels.value().images[k].pixels, f.panels.images[k].pixels) << "panel " << k;

  // Presented with its eye; the lens moves only when the volume does.
  ASSERT_TRUE(p.present(frame.value(), 7));
  ASSERT_EQ(shown.size(), 1u);
  EXPECT_EQ(shown[0].eye, "left");
  EXPECT_EQ(shown[0].sequence, 7);
  EXPECT_EQ(frame.value().stages.back().stage, "sink");
  ASSERT_TRUE(p.process(scene::Eye::right, stack, 1));
  EXPECT_EQ(p.lens_commands(), 1);
  p.set_tracker(std::make_unique<display::FixedGaze>(1.0));
  ASSERT_TRUE(p.process(scene::Eye::left, stack, 2));
  EXPECT_EQ(p.lens_commands(), 2);
  test::expect_no_validation_errors();
}

// Looking nearer (or farther) than the capture covers keeps the display running: the volume
// stays inside the captured stack's 0.5-3 D, and the frame says it was moved.
// The demo scene's pipeline at 32x19, without motion compensation.
core::Result<std::unique_ptr<pipeline::FramePipeline>> small_demo_pipeline() {
  auto sc = scene::load_scene(test::source_dir() / "content/demo/desk.mrscene");
  if (!sc) return sc.error();
  pipeline::FramePipelineSettings settings;
  settings.width_px = 32;
  settings.height_px = 19;
  settings.motion = motion::FlowMethod::none;
  return pipeline::FramePipeline::create(test::gpu_context(), std::move(sc.value()), settings);
}

TEST(FramePipeline, AGazeBeyondTheCapturedRangeKeepsTheVolumeInsideIt) {
  auto made = small_demo_pipeline();
  ASSERT_TRUE(made) << made.error().message;
  pipeline::FramePipeline& p = *made.value();
  std::vector<display::DisplayFrame> shown;
  p.set_sink(std::make_unique<KeepingSink>(shown));
  const double half = 0.5 * p.layout().volume_D;
  for (double looked : {3.9, 0.2, 1.5}) {
    p.set_tracker(std::make_unique<display::FixedGaze>(looked));
    auto frame = p.process(scene::Eye::left, gradient_stack(40, 24), 0);
    ASSERT_TRUE(frame) << looked << ": " << frame.error().message;
    const auto& d = frame.value().display;
    EXPECT_LE(d.stack_focus_D.front(), 3.0 + 1e-9) << looked;
    EXPECT_GE(d.stack_focus_D.back(), 0.5 - 1e-9) << looked;
    EXPECT_EQ(d.clamped, looked != 1.5) << looked;
    if (looked == 3.9) {
      EXPECT_NEAR(d.layout.center_D, 3.0 - half, 1e-9);
    }
    ASSERT_TRUE(p.present(frame.value(), 0));
    EXPECT_EQ(shown.back().volume_clamped, looked != 1.5);
  }
  test::expect_no_validation_errors();
}

// A display lens that answers garbage (here: fails) when told to; otherwise the simulated one.
class FlakyLens : public rig::LensDriver {
 public:
  bool failing = false;
  std::string describe() const override { return "flaky lens"; }
  core::Status set_focal_power(double d) override {
    if (failing) return core::make_error("flaky lens: unexpected bytes 4e 4e");
    return lens_.set_focal_power(d);
  }
  core::Result<double> focal_power() override { return lens_.focal_power(); }
  core::Status set_current(double mA) override { return lens_.set_current(mA); }
  core::Result<double> current() override { return lens_.current(); }
  core::Result<double> temperature_C() override { return lens_.temperature_C(); }

 private:
  rig::SimulatedLens lens_{{}, [] { return 0.0; }};
};

// A display lens that fails mid-run does not stop the display: the frame is decomposed for the
// volume where the lens still is, the failure is counted, and the lens is tried again (and
// follows the gaze again) once it answers.
TEST(FramePipeline, ADisplayLensFailingMidRunKeepsTheVolumeWhereTheLensIs) {
  auto made = small_demo_pipeline();
  ASSERT_TRUE(made) << made.error().message;
  pipeline::FramePipeline& p = *made.value();
  FlakyLens lens;
  p.set_display_lens(&lens);
  const rig::AssembledStack stack = gradient_stack(40, 24);
  p.set_tracker(std::make_unique<display::FixedGaze>(2.0));
  ASSERT_TRUE(p.process(scene::Eye::left, stack, 0));
  lens.failing = true;
  p.set_tracker(std::make_unique<display::FixedGaze>(1.2));
  for (int i = 1; i <= 2; ++i) {
    auto held = p.process(scene::Eye::left, stack, i);
    ASSERT_TRUE(held) << held.error().message;
    EXPECT_DOUBLE_EQ(held.value().display.layout.center_D, 2.0) << "where the lens still is";
    EXPECT_EQ(held.value().mixed.stack.focus_D, display::stack_focus_D(held.value().display.layout));
  }
  EXPECT_EQ(p.lens_errors(), 2);
  EXPECT_EQ(p.lens_commands(), 1);
  lens.failing = false;
  auto back = p.process(scene::Eye::left, stack, 3);
  ASSERT_TRUE(back);
  EXPECT_DOUBLE_EQ(back.value().display.layout.center_D, 1.2);
  EXPECT_EQ(p.lens_commands(), 2);
  test::expect_no_validation_errors();
}

TEST(FramePipeline, RefusesASceneSwapThatChangesThePanelCount) {
  gpu::Context& ctx = test::gpu_context();
  auto sc = scene::load_scene(test::source_dir() / "content/demo/desk.mrscene");
  ASSERT_TRUE(sc);
  pipeline::FramePipelineSettings settings;
  settings.width_px = 32;
  settings.height_px = 19;
  auto made = pipeline::FramePipeline::create(ctx, std::move(sc.value()), settings);
  ASSERT_TRUE(made) << made.error().message;
  auto other = scene::load_scene(test::source_dir() / "content/demo/desk.mrscene");
  ASSERT_TRUE(other);
  const int panels = made.value()->layout().panels;
  other.value().registry.view<scene::DisplayLayout>().each(
      [&](core::Entity, scene::DisplayLayout& d) { d.panels = panels == 2 ? 3 : 2; });
  auto swapped = made.value()->set_scene(std::move(other.value()));
  ASSERT_FALSE(swapped);
  EXPECT_NE(swapped.error().message.find("panels"), std::string::npos) << swapped.error().message;
  EXPECT_EQ(made.value()->layout().panels, panels);
}

}  // namespace
}  // namespace mrfs
