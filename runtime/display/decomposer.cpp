#include "runtime/display/decomposer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <tuple>

#include "engine/gpu/frame_graph.h"
#include "engine/optics/perceived.h"
#include "shaders/layer_sart_comp.h"
#include "shaders/layer_target_comp.h"

namespace mrfs::display {
using core::make_error;
using gpu::Usage;

namespace {
struct TargetParams {
  int32_t width, height;
  int32_t panel;
};
struct SartParams {
  int32_t width, height;
  int32_t panel;
  float inv_beta;
  float max_value;
};

constexpr VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
// layer_kernels.glsl: the uniform block of a pass's kernels; wider ones are read as a storage
// buffer.
constexpr VkDeviceSize kernel_uniform_bytes = 65536;
constexpr int sart_max_panels = 3;
constexpr int target_terms_per_pass = 8;

// The kernel passes' invocations across a row: each takes two neighbouring pixels
// (layer_kernels.glsl's convolved_pair).
uint32_t pixel_pairs(int width) {
  return uint32_t(width + 1) / 2;
}

size_t pixels_of(const Layout& l) {
  return size_t(l.processing_width_px) * l.processing_height_px;
}

// RGB of `count` pixels of `in` channels into vec4 pixels at dst (the fourth component 0). The
// stride is a constant so that the loop vectorizes (the general one below takes three times as
// long: 9 ms a 7-image stack at 1024x602).
template <int in>
void pack_rgb_of(const float* src, size_t count, float* dst) {
  for (size_t p = 0; p < count; ++p) {
    for (int c = 0; c < 3; ++c) dst[p * 4 + c] = src[p * in + c];
    dst[p * 4 + 3] = 0.0f;
  }
}

// Writes RGB of `img` into vec4 pixels at dst (the fourth component is 0).
void pack_rgb(const image::Image& img, float* dst) {
  const size_t n = size_t(img.width) * img.height;
  if (img.channels == 3) return pack_rgb_of<3>(img.pixels.data(), n, dst);
  if (img.channels == 4) return pack_rgb_of<4>(img.pixels.data(), n, dst);
  for (size_t p = 0; p < n; ++p)
    for (int c = 0; c < 4; ++c)
      dst[p * 4 + c] = c < 3 ? img.pixels[p * img.channels + std::min(c, img.channels - 1)] : 0.0f;
}
}  // namespace

core::Result<std::unique_ptr<Decomposer>> Decomposer::create(gpu::Context& ctx,
                                                             const Layout& layout) {
  if (auto s = validate(layout); !s) return s.error();
  std::unique_ptr<Decomposer> d(new Decomposer(ctx, layout));
  if (auto s = d->init(); !s) return s.error();
  return d;
}

Decomposer::~Decomposer() {
  vkDeviceWaitIdle(ctx_.device());
}

core::Status Decomposer::init() {
  weighted_ = make_layer_kernels(layout_, true);
  plain_ = make_layer_kernels(layout_, false);
  auto ts = gpu::TimestampQueries::create(ctx_, 2);
  if (!ts) return ts.error();
  timestamps_ = std::move(ts.value());

  // The stack and the panels are read as images, their images stacked vertically: the taller
  // must fit the device's images; the target (one image per panel) one storage-buffer binding.
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical_device(), &props);
  const int focal_images = weighted_.focal_images;
  const int stacked_images = std::max(focal_images, layout_.panels);
  if (uint64_t(stacked_images) * uint64_t(layout_.processing_height_px) >
      props.limits.maxImageDimension2D)
    return make_error("display: " + std::to_string(stacked_images) + " images of " +
                      std::to_string(layout_.processing_height_px) +
                      " rows stacked in one image exceed the device's " +
                      std::to_string(props.limits.maxImageDimension2D) +
                      " rows; use a coarser stack_spacing_D or a smaller processing size");
  const VkDeviceSize image_bytes = pixels_of(layout_) * 4 * sizeof(float);
  const VkDeviceSize stack_bytes = image_bytes * focal_images;
  const VkDeviceSize panel_bytes = image_bytes * layout_.panels;
  if (panel_bytes > props.limits.maxStorageBufferRange)
    return make_error("display: " + std::to_string(layout_.panels) + " panels at " +
                      std::to_string(layout_.processing_width_px) + "x" +
                      std::to_string(layout_.processing_height_px) + " (" +
                      std::to_string(panel_bytes >> 20) + " MiB) exceed the device's " +
                      std::to_string(props.limits.maxStorageBufferRange >> 20) +
                      " MiB storage-buffer range; use a smaller processing size");
  const uint32_t w = uint32_t(layout_.processing_width_px);
  const uint32_t h = uint32_t(layout_.processing_height_px);
  constexpr VkImageUsageFlags image_usage = VK_IMAGE_USAGE_STORAGE_BIT |
                                            VK_IMAGE_USAGE_TRANSFER_DST_BIT |
                                            VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  for (auto [image, count] : {std::pair{&stack_image_, focal_images},
                              {&panel_images_[0], layout_.panels},
                              {&panel_images_[1], layout_.panels}}) {
    auto i = gpu::Image2D::create(ctx_, w, h * uint32_t(count), VK_FORMAT_R32G32B32A32_SFLOAT,
                                  image_usage);
    if (!i) return i.error();
    *image = std::move(i.value());
  }
  auto make = [&](gpu::Buffer& b, VkDeviceSize bytes, VkBufferUsageFlags usage) -> core::Status {
    auto r = gpu::Buffer::create(ctx_, bytes, usage);
    if (!r) return r.error();
    b = std::move(r.value());
    return core::ok_status();
  };
  constexpr VkBufferUsageFlags staging =
      VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  for (auto [buffer, bytes, usage] :
       {std::tuple{&stack_, stack_bytes, staging},
        {&panels_, panel_bytes, staging},
        {&target_, panel_bytes, storage | VK_BUFFER_USAGE_TRANSFER_DST_BIT},
        {&plain_target_, panel_bytes, storage | VK_BUFFER_USAGE_TRANSFER_SRC_BIT}})
    if (auto s = make(*buffer, bytes, usage); !s) return s;
  return core::ok_status();
}

core::Result<Decomposer::KernelPass> Decomposer::make_kernel_pass(
    std::span<const uint32_t> spirv, std::span<const gpu::DescriptorBinding> bindings,
    size_t push_bytes, std::span<const int32_t> spec, const std::vector<float>& floats, int panel) {
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical_device(), &props);
  const VkDeviceSize uniform_range =
      std::min<VkDeviceSize>(kernel_uniform_bytes, props.limits.maxUniformBufferRange);
  const VkDeviceSize bytes = VkDeviceSize(floats.size() * sizeof(float) + 15) / 16 * 16;
  // layer_kernels.glsl's kernels_in_storage, then the pass's own constants.
  std::vector<int32_t> constants = {bytes > uniform_range};
  constants.insert(constants.end(), spec.begin(), spec.end());
  auto pipeline = gpu::ComputePipeline::create(ctx_, spirv, bindings, push_bytes, 2, constants);
  if (!pipeline) return pipeline.error();
  auto buffer =
      gpu::Buffer::create(ctx_, std::max<VkDeviceSize>(bytes, 16),
                          VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT | VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  if (!buffer) return buffer.error();
  KernelPass pass{panel, std::move(pipeline.value()), std::move(buffer.value())};
  pass.kernels.write(floats.data(), floats.size() * sizeof(float));
  for (VkDescriptorSet& set : pass.sets) {
    auto s = pass.pipeline.descriptors().allocate();
    if (!s) return s.error();
    set = s.value();
    gpu::DescriptorWriter()  // the same floats both ways; the pass reads one
        .buffer(3, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, pass.kernels.handle(),
                std::min(pass.kernels.size(), uniform_range))
        .buffer(4, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, pass.kernels.handle())
        .update(ctx_, set);
  }
  return pass;
}

core::Result<std::vector<Decomposer::KernelPass>*> Decomposer::kernel_passes(const LayerKernels& k,
                                                                             PassSet set) {
  const auto key = std::pair{&k, set};
  if (auto it = kernel_passes_.find(key); it != kernel_passes_.end()) return &it->second;
  auto made = set == PassSet::sart ? make_sart_passes(k)
                                   : make_target_passes(k, set == PassSet::target_with_plain);
  if (!made) return made.error();
  return &kernel_passes_.emplace(key, std::move(made.value())).first->second;
}

core::Result<std::vector<Decomposer::KernelPass>> Decomposer::make_sart_passes(
    const LayerKernels& k) {
  std::vector<KernelPass> passes;
  const gpu::DescriptorBinding bindings[5] = {gpu::storage_image(), gpu::storage_image(),
                                              gpu::storage_buffer(), gpu::uniform_buffer(),
                                              gpu::storage_buffer()};
  for (int j = 0; j < k.panels; ++j) {
    std::vector<int32_t> spec = {k.panels};  // layer_sart.comp's: panels, radii
    std::vector<float> weights;              // c~_kj, k = 0 .. N - 1
    for (int kk = 0; kk < sart_max_panels; ++kk) {
      if (kk >= k.panels) {
        spec.push_back(0);
        continue;
      }
      const optics::Kernel& c = k.panel_kernel(kk, j);
      spec.push_back(c.radius);
      weights.insert(weights.end(), c.weights.begin(), c.weights.end());
    }
    auto pass =
        make_kernel_pass(shaders::layer_sart_comp, bindings, sizeof(SartParams), spec, weights, j);
    if (!pass) return pass.error();
    for (int i = 0; i < 2; ++i)
      gpu::DescriptorWriter()
          .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, panel_images_[i].view(),
                 VK_IMAGE_LAYOUT_GENERAL)
          .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, panel_images_[1 - i].view(),
                 VK_IMAGE_LAYOUT_GENERAL)
          .buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, target_.handle())
          .update(ctx_, pass.value().sets[i]);
    passes.push_back(std::move(pass.value()));
  }
  return passes;
}

core::Result<std::vector<Decomposer::KernelPass>> Decomposer::make_target_passes(
    const LayerKernels& k, bool plain) {
  std::vector<KernelPass> passes;
  const gpu::DescriptorBinding bindings[5] = {gpu::storage_image(), gpu::storage_buffer(),
                                              gpu::storage_buffer(), gpu::uniform_buffer(),
                                              gpu::storage_buffer()};
  for (int j = 0; j < k.panels; ++j) {
    // The focal images that count (all of them where the plain target is made beside it).
    std::vector<int> images;
    for (int i = 0; i < k.focal_images; ++i)
      if (plain || k.weight(i, j) != 0.0f) images.push_back(i);
    // A panel that no focal image weighs still gets its (zero) target from one pass.
    for (size_t first = 0; first == 0 || first < images.size(); first += target_terms_per_pass) {
      const size_t count = std::min(images.size() - first, size_t(target_terms_per_pass));
      // layer_target.comp's constants: plain, accumulate, term count, radii; its floats: per
      // term the focal image and its weight, then the kernels.
      std::vector<int32_t> spec = {plain, first > 0, int32_t(count)};
      std::vector<float> floats(size_t(target_terms_per_pass) * 4, 0.0f);
      for (size_t t = 0; t < size_t(target_terms_per_pass); ++t) {
        if (t >= count) {
          spec.push_back(0);
          continue;
        }
        const int i = images[first + t];
        const optics::Kernel& c = k.psf(i, j);
        spec.push_back(c.radius);
        floats[t * 4] = float(i);
        floats[t * 4 + 1] = k.weight(i, j);
        floats.insert(floats.end(), c.weights.begin(), c.weights.end());
      }
      auto pass = make_kernel_pass(shaders::layer_target_comp, bindings, sizeof(TargetParams), spec,
                                   floats, j);
      if (!pass) return pass.error();
      gpu::DescriptorWriter()
          .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, stack_image_.view(), VK_IMAGE_LAYOUT_GENERAL)
          .buffer(1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, target_.handle())
          .buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, plain_target_.handle())
          .update(ctx_, pass.value().sets[0]);
      passes.push_back(std::move(pass.value()));
    }
  }
  return passes;
}

core::Status Decomposer::check_target(const image::FocalStack& target) const {
  const std::vector<double> focus = stack_focus_D(layout_);
  if (target.size() != focus.size())
    return make_error("display: the layout " + layout_name(layout_) + " needs " +
                      std::to_string(focus.size()) + " focal images, the stack has " +
                      std::to_string(target.size()) + " (resample it to stack_focus_D)");
  for (size_t i = 0; i < focus.size(); ++i) {
    if (std::abs(target.focus_D[i] - focus[i]) > 1e-4)
      return make_error("display: focal image " + std::to_string(i) + " is focused at " +
                        std::to_string(target.focus_D[i]) + " D, the layout needs " +
                        std::to_string(focus[i]) + " D");
    const image::Image& img = target.images[i];
    if (img.width != layout_.processing_width_px || img.height != layout_.processing_height_px)
      return make_error("display: focal image " + std::to_string(i) + " is " +
                        std::to_string(img.width) + "x" + std::to_string(img.height) +
                        ", the layout processes " + std::to_string(layout_.processing_width_px) +
                        "x" + std::to_string(layout_.processing_height_px));
    for (float v : img.pixels)
      if (!std::isfinite(v))
        return make_error("display: focal image " + std::to_string(i) +
                          " has NaN or infinite pixels");
  }
  return core::ok_status();
}

core::Result<double> Decomposer::upload_inputs() {
  gpu::FrameGraph g;
  const auto stack_staging = g.import_buffer("stack_staging", stack_.handle());
  const auto panels_staging = g.import_buffer("panels_staging", panels_.handle());
  const auto stack = g.import_image("stack", stack_image_.handle(), stack_image_.aspect());
  const gpu::ResourceId panels[2] = {
      g.import_image("panels_a", panel_images_[0].handle(), panel_images_[0].aspect()),
      g.import_image("panels_b", panel_images_[1].handle(), panel_images_[1].aspect())};
  // Both ping-pong images start as the starting panels, so both are defined from here on.
  g.add_pass("display_upload",
             {{stack_staging, Usage::transfer_src},
              {panels_staging, Usage::transfer_src},
              {stack, Usage::transfer_dst},
              {panels[0], Usage::transfer_dst},
              {panels[1], Usage::transfer_dst}},
             [this](VkCommandBuffer cmd) {
               const VkBufferImageCopy s = gpu::whole_image_copy(stack_image_);
               vkCmdCopyBufferToImage(cmd, stack_.handle(), stack_image_.handle(),
                                      VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &s);
               const VkBufferImageCopy p = gpu::whole_image_copy(panel_images_[0]);
               for (const gpu::Image2D& image : panel_images_)
                 vkCmdCopyBufferToImage(cmd, panels_.handle(), image.handle(),
                                        VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &p);
             });
  g.mark_output(stack, Usage::compute_read);
  for (const gpu::ResourceId p : panels) g.mark_output(p, Usage::compute_read);
  return gpu::run_graph_timed(ctx_, g, timestamps_);
}

core::Result<double> Decomposer::precompute(Target t) {
  gpu::FrameGraph g;
  const auto target = g.import_buffer("target", target_.handle());
  const auto plain_target = g.import_buffer("plain_target", plain_target_.handle());
  if (t == Target::copy_plain) {
    g.add_pass("display_plain_target",
               {{plain_target, Usage::transfer_src}, {target, Usage::transfer_dst}},
               [this](VkCommandBuffer cmd) {
                 const VkBufferCopy all{0, 0, target_.size()};
                 vkCmdCopyBuffer(cmd, plain_target_.handle(), target_.handle(), 1, &all);
               });
  } else {
    const bool plain = t == Target::convolve_with_plain;
    auto passes = kernel_passes(*active_, plain ? PassSet::target_with_plain : PassSet::target);
    if (!passes) return passes.error();
    const auto stack = g.import_image("stack", stack_image_.handle(), stack_image_.aspect(),
                                      VK_IMAGE_LAYOUT_GENERAL);
    // A panel's passes after its first add to the targets.
    int last_panel = -1;
    for (KernelPass& pass : *passes.value()) {
      const Usage written =
          pass.panel == last_panel ? Usage::compute_read_write : Usage::compute_write;
      last_panel = pass.panel;
      std::vector<gpu::Access> access = {{stack, Usage::compute_read}, {target, written}};
      if (plain) access.push_back({plain_target, written});
      const TargetParams p{layout_.processing_width_px, layout_.processing_height_px, pass.panel};
      g.add_pass("display_target", access, [p, &pass](VkCommandBuffer cmd) {
        pass.pipeline.dispatch(cmd, pass.sets[0], &p, sizeof p, pixel_pairs(p.width),
                               uint32_t(p.height), 8, 8);
      });
    }
    if (plain) g.mark_output(plain_target, Usage::compute_read);
  }
  g.mark_output(target, Usage::compute_read);
  return gpu::run_graph_timed(ctx_, g, timestamps_);
}

core::Result<double> Decomposer::iterate(int count, int& current) {
  auto passes = kernel_passes(*active_, PassSet::sart);
  if (!passes) return passes.error();
  gpu::FrameGraph g;
  const gpu::ResourceId panels[2] = {
      g.import_image("panels_a", panel_images_[0].handle(), panel_images_[0].aspect(),
                     VK_IMAGE_LAYOUT_GENERAL),
      g.import_image("panels_b", panel_images_[1].handle(), panel_images_[1].aspect(),
                     VK_IMAGE_LAYOUT_GENERAL)};
  const auto staging = g.import_buffer("panels_staging", panels_.handle());
  const auto target = g.import_buffer("target", target_.handle());
  for (int it = 0; it < count; ++it) {
    const int from = (current + it) % 2;
    for (KernelPass& pass : *passes.value()) {
      const SartParams p{layout_.processing_width_px, layout_.processing_height_px, pass.panel,
                         active_->inv_beta[size_t(pass.panel)], float(layout_.max_value)};
      g.add_pass("display_sart",
                 {{panels[from], Usage::compute_read},
                  {target, Usage::compute_read},
                  {panels[1 - from], Usage::compute_write}},
                 [p, from, &pass](VkCommandBuffer cmd) {
                   pass.pipeline.dispatch(cmd, pass.sets[from], &p, sizeof p, pixel_pairs(p.width),
                                          uint32_t(p.height), 8, 8);
                 });
    }
  }
  current = (current + count) % 2;
  const int last = current;
  g.add_pass("display_read_back",
             {{panels[last], Usage::transfer_src}, {staging, Usage::transfer_dst}},
             [this, last](VkCommandBuffer cmd) {
               const VkBufferImageCopy region = gpu::whole_image_copy(panel_images_[last]);
               vkCmdCopyImageToBuffer(cmd, panel_images_[last].handle(),
                                      VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                      panels_.handle(), 1, &region);
             });
  g.mark_output(staging, Usage::host_read);
  g.mark_output(panels[last], Usage::compute_read);
  return gpu::run_graph_timed(ctx_, g, timestamps_);
}

PanelImages Decomposer::read_panels() const {
  PanelImages out;
  out.panel_D = panel_positions_D(layout_);
  const size_t n = pixels_of(layout_);
  const float* data = static_cast<const float*>(panels_.mapped());
  for (int j = 0; j < layout_.panels; ++j) {
    image::Image img(layout_.processing_width_px, layout_.processing_height_px, 3);
    const float* src = data + size_t(j) * n * 4;
    for (size_t p = 0; p < n; ++p)
      for (int c = 0; c < 3; ++c) img.pixels[p * 3 + c] = src[p * 4 + c];
    out.images.push_back(std::move(img));
  }
  return out;
}

core::Result<PanelImages> Decomposer::run_sart(const image::FocalStack& target, const Options& o,
                                               int weighted_iterations) {
  const int iterations = o.iterations >= 0 ? o.iterations : layout_.iterations;
  const size_t n = pixels_of(layout_);
  float* stack = static_cast<float*>(stack_.mapped());
  for (size_t i = 0; i < target.size(); ++i) pack_rgb(target.images[i], stack + i * n * 4);
  float* start = static_cast<float*>(panels_.mapped());
  if (o.initial) {
    if (o.initial->size() != size_t(layout_.panels))
      return make_error("display: the initial solution has " + std::to_string(o.initial->size()) +
                        " panels, the layout " + std::to_string(layout_.panels));
    for (int j = 0; j < layout_.panels; ++j) {
      const image::Image& img = (*o.initial)[size_t(j)];
      if (img.width != layout_.processing_width_px || img.height != layout_.processing_height_px)
        return make_error("display: the initial panel images have the wrong size");
      pack_rgb(img, start + size_t(j) * n * 4);
    }
  } else {
    std::fill(start, start + size_t(layout_.panels) * n * 4, 0.0f);
  }
  DecompositionTimings t;
  auto uploaded = upload_inputs();
  if (!uploaded) return uploaded.error();
  t.precompute_ms += uploaded.value();
  int current = 0;
  // The weighted iterations first, then plain ones; each phase precomputes its own target.
  const int weighted = std::clamp(weighted_iterations, 0, iterations);
  for (auto [kernels, count] :
       {std::pair{&weighted_, weighted}, {&plain_, iterations - weighted}}) {
    if (count == 0) continue;
    active_ = kernels;
    // The plain target comes from the weighted phase's convolutions where there was one.
    const bool plain_follows = kernels == &weighted_ && iterations > weighted;
    const Target made = kernels == &plain_ && weighted > 0 ? Target::copy_plain
                        : plain_follows                    ? Target::convolve_with_plain
                                                           : Target::convolve;
    auto pre = precompute(made);
    if (!pre) return pre.error();
    t.precompute_ms += pre.value();
    // With a callback, one iteration per submit so that each iterate can be read back.
    const int batch = o.on_iteration ? 1 : count;
    for (int k = 0; k < count; k += batch) {
      auto ms = iterate(batch, current);
      if (!ms) return ms.error();
      t.iterations_ms += ms.value();
      t.iterations += batch;
      if (o.on_iteration) {
        PanelImages p = read_panels();
        p.timings = t;
        o.on_iteration(t.iterations, p);
      }
    }
  }
  PanelImages out = read_panels();
  out.timings = t;
  return out;
}

core::Result<PanelImages> Decomposer::decompose(const image::FocalStack& target, const Options& o) {
  if (auto s = check_target(target); !s) return s.error();
  if (layout_.solver != Solver::fourier)
    return run_sart(target, o,
                    layout_.solver == Solver::weighted_sart ? layout_.weighted_iterations : 0);
  if (!fourier_plan_) fourier_plan_ = make_fourier_plan(layout_);
  const auto start = std::chrono::steady_clock::now();
  auto solved = solve_fourier(layout_, target, fourier_plan_.get());
  if (!solved) return solved.error();
  const double fourier_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const int refine = o.iterations >= 0 ? o.iterations : layout_.iterations;
  if (refine == 0) {
    solved.value().timings.fourier_ms = fourier_ms;
    return solved;
  }
  // Refinement restores what the clamp took, on the weighted-then-plain schedule: a weighted
  // iteration costs about half a plain one (smaller kernels), and one or two of them keep the
  // solution's quality (on content/eval, 2L-0.6D: 37.92 / 37.98 dB after 1 / 2, plain 37.96 /
  // 38.05); more would drift to the weighted fixed point, which lies lower.
  Options r = o;
  r.iterations = refine;
  r.initial = &solved.value().images;
  auto refined = run_sart(target, r, layout_.weighted_iterations);
  if (!refined) return refined.error();
  refined.value().timings.fourier_ms = fourier_ms;
  return refined;
}

image::Image perceive(const PanelImages& panels, const Layout& layout, double eye_focus_D) {
  const image::Image& first = panels.images.at(0);
  image::Image seen(first.width, first.height, first.channels);
  std::vector<std::span<const float>> views;
  for (const image::Image& p : panels.images) views.emplace_back(p.pixels);
  optics::perceive(views, panels.panel_D, {first.width, first.height, first.channels},
                   eye_model(layout), eye_focus_D, seen.pixels);
  return seen;
}

}  // namespace mrfs::display
