#include "runtime/rig/synthetic_capture.h"

#include <chrono>
#include <cmath>

#include "engine/render/focal_stack.h"
#include "engine/render/renderer.h"
#include "engine/scene/animation.h"
#include "engine/scene/assets.h"
#include "engine/scene/scene_file.h"

namespace mrfs::rig {

using core::make_error;

struct SyntheticCapture::State {
  std::filesystem::path scene_file;
  SyntheticOptions options;
  scene::Scene scene;
  scene::RestPoses rest;
  scene::AssetCache assets;
  std::unique_ptr<render::Renderer> raster;
  std::unique_ptr<render::FocalStackRenderer> focal;
  render::FocalStackSetup setup;
  bool started = false;
  uint64_t next = 0;
  StreamStatistics stats;
  std::optional<GroundTruth> truth;

  // Renders the scene posed at t_s at the given focus distances, as linear RGB.
  core::Result<image::FocalStack> render_at(double t_s, std::vector<double> focus_D) {
    scene::pose_scene(scene, rest, t_s);
    render::FocalStackSetup s = setup;
    s.focus_D = std::move(focus_D);
    auto r = focal->render(scene, assets, scene::Eye::left, s);
    if (!r) return r.error();
    image::FocalStack out;
    out.focus_D = s.focus_D;
    for (const image::Image& img : r.value().stack.images) out.images.push_back(image::to_rgb(img));
    return out;
  }

  // The true depth of the scene posed at t_s, seen from the camera's centre (metres).
  core::Result<image::Image> depth_at(double t_s) {
    scene::pose_scene(scene, rest, t_s);
    const core::Entity camera = render::find_camera(scene, scene::Eye::left);
    auto view = render::camera_view(scene, camera, setup.width_px, setup.height_px);
    if (!view) return view.error();
    auto r = raster->render(scene, assets, view.value(), nullptr, render::Draws::virtual_only);
    if (!r) return r.error();
    return std::move(r.value().depth);
  }

  // Frame k's image: at the exposure's middle with the lens's mean power, or the average of
  // exposure_samples instants across it, each posed and focused where the lens is then.
  core::Result<image::FocalStack> expose(uint64_t k) {
    const int n = options.exposure_samples;
    const Window w = exposure_window(options.schedule, k);
    if (n == 1)
      return render_at(options.start_s + 0.5 * (w.open_s + w.close_s), {exposed_focus_D(k)});
    std::vector<double> times(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i)
      times[size_t(i)] = w.open_s + (w.close_s - w.open_s) * (i + 0.5) / n;
    const std::vector<double> lens = lens_D_at(options.schedule, times);
    image::FocalStack sum;
    for (int i = 0; i < n; ++i) {
      auto one = render_at(options.start_s + times[size_t(i)], {lens[size_t(i)]});
      if (!one) return one.error();
      if (sum.images.empty()) {
        sum = std::move(one.value());
        continue;
      }
      for (size_t p = 0; p < sum.images[0].pixels.size(); ++p)
        sum.images[0].pixels[p] += one.value().images[0].pixels[p];
    }
    for (float& v : sum.images[0].pixels) v /= float(n);
    return sum;
  }

  // The lens's mean focal power over frame k's exposure, from the response model.
  double exposed_focus_D(uint64_t k) const {
    const Window w = exposure_window(options.schedule, k);
    constexpr int samples = 16;
    std::vector<double> times(samples);
    for (int i = 0; i < samples; ++i)
      times[size_t(i)] = w.open_s + (w.close_s - w.open_s) * (i + 0.5) / samples;
    const std::vector<double> lens = lens_D_at(options.schedule, times);
    double sum = 0;
    for (double d : lens) sum += d;
    return sum / samples;
  }
};

core::Result<std::unique_ptr<SyntheticCapture>> SyntheticCapture::create(
    gpu::Context& ctx, const std::filesystem::path& scene_file, SyntheticOptions options) {
  if (auto v = validate(options.schedule); !v) return v.error();
  if (options.accum_grid < 1 || options.accum_grid > 64)
    return make_error("synthetic capture: accum_grid must lie in [1, 64]");
  if (options.exposure_samples < 1 || options.exposure_samples > 64)
    return make_error("synthetic capture: exposure_samples must lie in [1, 64]");
  auto state = std::make_unique<State>();
  state->scene_file = scene_file;
  auto loaded = scene::load_scene(scene_file);
  if (!loaded) return loaded.error();
  state->scene = std::move(loaded.value());
  if (!render::has_visible_content(state->scene))
    return make_error(scene_file.string() + ": nothing to film (no visible VirtualContent mesh)");
  state->rest = scene::rest_poses(state->scene);
  state->options = std::move(options);
  const SyntheticOptions& o = state->options;
  auto setup = render::focal_stack_setup(state->scene, scene::Eye::left, o.schedule.focus_D,
                                         o.width, o.height);
  if (!setup) return make_error(scene_file.string() + ": " + setup.error().message);
  state->setup = setup.value();
  state->setup.settings.method = scene::FocalStackMethod::accum;
  state->setup.settings.accum_grid = o.accum_grid;
  // The lens may sit a little beyond the nominal range while it moves: keep the MPI range wide.
  state->setup.settings.mpi_far_D = 0.0f;
  state->setup.settings.mpi_near_D = 100.0f;
  if (auto v = render::validate(state->setup); !v)
    return make_error(scene_file.string() + ": " + v.error().message);
  auto raster = render::Renderer::create(ctx);
  if (!raster) return raster.error();
  state->raster = std::move(raster.value());
  auto focal = render::FocalStackRenderer::create(ctx, *state->raster);
  if (!focal) return focal.error();
  state->focal = std::move(focal.value());
  return std::unique_ptr<SyntheticCapture>(new SyntheticCapture(std::move(state)));
}

SyntheticCapture::SyntheticCapture(std::unique_ptr<State> state) : state_(std::move(state)) {}
SyntheticCapture::~SyntheticCapture() = default;

std::string SyntheticCapture::describe() const {
  return "synthetic:" + state_->scene_file.string();
}

std::string SyntheticCapture::renderer_description() const {
  const int g = state_->options.accum_grid;
  const int n = state_->options.exposure_samples;
  return "accumulation buffer, " + std::to_string(g) + "x" + std::to_string(g) +
         " views over the aperture (thin lens), " +
         (n == 1 ? std::string("rendered at the middle of each exposure")
                 : "averaged over " + std::to_string(n) + " instants of each exposure");
}

int SyntheticCapture::width() const {
  return state_->setup.width_px;
}
int SyntheticCapture::height() const {
  return state_->setup.height_px;
}

core::Status SyntheticCapture::configure(const CaptureConfig& config) {
  const CaptureConfig defaults;
  if (config.exposure_ms != defaults.exposure_ms || config.frame_rate_hz != defaults.frame_rate_hz)
    return make_error(describe() + ": exposure and frame rate come from the lens schedule");
  return core::ok_status();
}

core::Status SyntheticCapture::start() {
  state_->started = true;
  state_->next = 0;
  state_->stats = {};
  state_->truth.reset();
  return core::ok_status();
}

void SyntheticCapture::stop() {
  state_->started = false;
}

core::Result<std::optional<Frame>> SyntheticCapture::next_frame(std::chrono::milliseconds) {
  State& s = *state_;
  if (!s.started) return make_error(describe() + ": next_frame before start");
  const LensSchedule& schedule = s.options.schedule;
  const uint64_t k = s.next;
  const Window w = exposure_window(schedule, k);
  const double mid_s = s.options.start_s + 0.5 * (w.open_s + w.close_s);
  auto stack = s.expose(k);
  if (!stack) {
    ++s.stats.failed;
    return make_error(describe() + ": frame " + std::to_string(k) + ": " + stack.error().message);
  }
  Frame f;
  f.sequence = k;
  f.device_time_ns = int64_t(std::llround(w.open_s * 1e9));
  f.host_time_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                       std::chrono::steady_clock::now().time_since_epoch())
                       .count();
  f.focus_D = frame_focus_D(schedule, k);
  f.exposure_ms = schedule.exposure_ms;
  f.image = std::move(stack.value().images[0]);
  auto depth = s.depth_at(mid_s);
  if (!depth) {
    ++s.stats.failed;
    return make_error(describe() + ": depth of frame " + std::to_string(k) + ": " +
                      depth.error().message);
  }
  f.depth_m = std::move(depth.value());
  ++s.stats.completed;
  ++s.next;

  const size_t n = schedule.stack_size();
  if (s.options.ground_truth && (k + 1) % n == 0) {
    auto truth = s.render_at(mid_s, schedule.focus_D);
    if (!truth)
      return make_error(describe() + ": ground truth of stack " + std::to_string(k / n) + ": " +
                        truth.error().message);
    s.truth =
        GroundTruth{k / n, k + 1 - n,
                    f.device_time_ns + int64_t(std::llround(0.5 * schedule.exposure_ms * 1e6)),
                    std::move(truth.value())};
  }
  return std::optional<Frame>(std::move(f));
}

StreamStatistics SyntheticCapture::statistics() const {
  return state_->stats;
}

std::optional<GroundTruth> SyntheticCapture::take_ground_truth() {
  std::optional<GroundTruth> out = std::move(state_->truth);
  state_->truth.reset();
  return out;
}

}  // namespace mrfs::rig
