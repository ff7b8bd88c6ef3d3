#include "runtime/motion/motion_kernels.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <optional>
#include <tuple>

#include "engine/gpu/frame_graph.h"
#include "shaders/flow_concat_comp.h"
#include "shaders/flow_remap_comp.h"
#include "shaders/patchmatch_comp.h"

namespace mrfs::motion {

using core::make_error;
using gpu::Usage;

namespace {

struct PatchParams {
  int32_t width, height;
  int32_t jump;
  int32_t search;
  int32_t step;
  uint32_t seed;
};
struct SizeParams {
  int32_t width, height;
};

constexpr VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
// PatchMatch's flows and costs: written as storage buffers, read as uniform texel buffers.
constexpr VkBufferUsageFlags patch_state = storage | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT;

// The widest pad of the packed luma: radius + 1 of the largest patch validate() accepts.
constexpr int max_luma_pad = 31 / 2 + 1;

// Writes a level's luma into its staging buffer as patchmatch.comp reads it: (w + 2 pad) x
// (h + 2 pad) RGBA texels, texel (x, y) holding the luma at (x - pad + k * stride, y - pad) for
// k = 0..3, clamped to the image.
void write_packed_luma(const std::vector<float>& luma, int w, int h, int pad, int stride,
                       gpu::Buffer& staging) {
  const int pw = w + 2 * pad, ph = h + 2 * pad;
  MRFS_ASSERT(VkDeviceSize(pw) * VkDeviceSize(ph) * 16 <= staging.size(),
              "packed luma larger than its staging buffer");
  float* texel = static_cast<float*>(staging.mapped());
  for (int y = 0; y < ph; ++y) {
    const float* row = luma.data() + size_t(std::clamp(y - pad, 0, h - 1)) * size_t(w);
    for (int x = 0; x < pw; ++x)
      for (int k = 0; k < 4; ++k) *texel++ = row[std::clamp(x - pad + k * stride, 0, w - 1)];
  }
}

// Copies a level's packed luma (w x h texels) from its staging buffer into the top-left corner
// of its image.
void copy_luma(VkCommandBuffer cmd, const gpu::Buffer& staging, const gpu::Image2D& image, int w,
               int h) {
  VkBufferImageCopy region{};
  region.bufferRowLength = uint32_t(w);
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {uint32_t(w), uint32_t(h), 1};
  vkCmdCopyBufferToImage(cmd, staging.handle(), image.handle(),
                         VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
}

void write_flow(gpu::Buffer& b, const FlowField& f) {
  std::memcpy(b.mapped(), f.pixels.data(), f.pixels.size() * sizeof(float));
}

FlowField read_flow(const gpu::Buffer& b, int w, int h) {
  FlowField f(w, h, 2);
  std::memcpy(f.pixels.data(), b.mapped(), f.pixels.size() * sizeof(float));
  return f;
}

core::Status check_flow(const FlowField& f, int w, int h, const std::string& what) {
  if (f.channels != 2 || f.width != w || f.height != h)
    return make_error(what + ": a flow must have 2 channels and the image's size");
  for (float v : f.pixels)
    if (!std::isfinite(v)) return make_error(what + ": NaN or infinite flow vectors");
  return core::ok_status();
}

}  // namespace

core::Status validate(const PatchMatchOptions& o) {
  if (o.patch_size < 1 || o.patch_size > 31 || o.patch_size % 2 == 0)
    return make_error("patchmatch: patch_size must be odd, 1..31");
  if (o.patch_stride < 1 || o.patch_stride > 16)
    return make_error("patchmatch: patch_stride must be 1..16");
  if (o.sparse_min_width < 1) return make_error("patchmatch: sparse_min_width must be positive");
  if (o.jump_steps < 1 || o.jump_steps > 64)
    return make_error("patchmatch: jump_steps must be 1..64");
  if (o.search_radius < 0 || o.search_radius > 4096)
    return make_error("patchmatch: search_radius must be 0..4096");
  if (o.max_levels < 1 || o.max_levels > 16)
    return make_error("patchmatch: max_levels must be 1..16");
  if (o.refine_steps < 0 || o.refine_steps > 64)
    return make_error("patchmatch: refine_steps must be 0..64");
  if (o.refine_radius < 0 || o.refine_radius > 4096)
    return make_error("patchmatch: refine_radius must be 0..4096");
  return core::ok_status();
}

int patch_stride_at(const PatchMatchOptions& o, int width) {
  return width >= o.sparse_min_width ? o.patch_stride : 1;
}

std::vector<std::pair<int, int>> pyramid_sizes(const PatchMatchOptions& o, int w, int h) {
  std::vector<std::pair<int, int>> sizes = {{w, h}};
  while (int(sizes.size()) < o.max_levels &&
         std::max(sizes.back().first, sizes.back().second) >= 64)
    sizes.push_back({(sizes.back().first + 1) / 2, (sizes.back().second + 1) / 2});
  return sizes;
}

std::vector<float> half_size_luma(const std::vector<float>& luma, int w, int h) {
  const int hw = (w + 1) / 2, hh = (h + 1) / 2;
  std::vector<float> out(size_t(hw) * size_t(hh));
  for (int y = 0; y < hh; ++y)
    for (int x = 0; x < hw; ++x) {
      const size_t y0 = size_t(2 * y) * w, y1 = size_t(std::min(2 * y + 1, h - 1)) * w;
      const size_t x0 = size_t(2 * x), x1 = size_t(std::min(2 * x + 1, w - 1));
      out[size_t(y) * hw + x] =
          0.25f * (luma[y0 + x0] + luma[y0 + x1] + luma[y1 + x0] + luma[y1 + x1]);
    }
  return out;
}

std::vector<std::vector<float>> luma_pyramid(const image::Image& img,
                                             const std::vector<std::pair<int, int>>& sizes) {
  std::vector<std::vector<float>> levels = {luma(img)};
  for (size_t l = 1; l < sizes.size(); ++l)
    levels.push_back(half_size_luma(levels.back(), sizes[l - 1].first, sizes[l - 1].second));
  return levels;
}

FlowField upsample_offsets(const FlowField& coarse, int w, int h) {
  FlowField out(w, h, 2);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 2; ++c)
        out.at(x, y, c) = 2.0f * std::round(coarse.at(std::min(x / 2, coarse.width - 1),
                                                      std::min(y / 2, coarse.height - 1), c));
  return out;
}

PatchMatchStep patchmatch_step(const PatchMatchOptions& o, int w, int h, bool coarsest, int step) {
  const int halvings = std::min(step / 2, 30);
  if (!coarsest)
    return {std::max(1, 4 >> std::min(step, 30)),
            o.refine_radius == 0 ? 0 : std::max(1, o.refine_radius >> halvings)};
  int longest = 1;
  while (longest * 2 <= std::max(w, h) / 2) longest *= 2;
  return {std::max(1, longest >> std::min(step, 30)),
          o.search_radius == 0 ? 0 : std::max(1, o.search_radius >> halvings)};
}

core::Result<std::unique_ptr<MotionKernels>> MotionKernels::create(gpu::Context& ctx) {
  std::unique_ptr<MotionKernels> k(new MotionKernels(ctx));
  if (auto s = k->init(); !s) return s.error();
  return k;
}

MotionKernels::~MotionKernels() {
  vkDeviceWaitIdle(ctx_.device());
}

core::Status MotionKernels::init() {
  const gpu::DescriptorBinding three[3] = {gpu::storage_buffer(), gpu::storage_buffer(),
                                           gpu::storage_buffer()};
  auto c =
      gpu::ComputePipeline::create(ctx_, shaders::flow_concat_comp, three, sizeof(SizeParams), 1);
  if (!c) return c.error();
  concat_ = std::move(c.value());
  auto r =
      gpu::ComputePipeline::create(ctx_, shaders::flow_remap_comp, three, sizeof(SizeParams), 1);
  if (!r) return r.error();
  remap_ = std::move(r.value());
  auto t = gpu::TimestampQueries::create(ctx_, 2);
  if (!t) return t.error();
  timestamps_ = std::move(t.value());
  return core::ok_status();
}

core::Status MotionKernels::ensure_size(int w, int h) {
  if (w == width_ && h == height_) return core::ok_status();
  vkDeviceWaitIdle(ctx_.device());
  const VkDeviceSize n = VkDeviceSize(w) * VkDeviceSize(h);
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical_device(), &props);
  if (n * 16 > props.limits.maxStorageBufferRange)
    return make_error("motion: " + std::to_string(w) + "x" + std::to_string(h) +
                      " exceeds the device's storage-buffer range");
  if (n > props.limits.maxTexelBufferElements)
    return make_error("motion: " + std::to_string(w) + "x" + std::to_string(h) +
                      " exceeds the device's texel-buffer size");
  const VkDeviceSize padded = VkDeviceSize(w + 2 * max_luma_pad) * (h + 2 * max_luma_pad);
  for (auto* image : {&luma_image_a_, &luma_image_b_}) {
    auto i = gpu::Image2D::create(ctx_, uint32_t(w + 2 * max_luma_pad),
                                  uint32_t(h + 2 * max_luma_pad), VK_FORMAT_R32G32B32A32_SFLOAT,
                                  VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT);
    if (!i) return i.error();
    *image = std::move(i.value());
  }
  for (auto [buffer, bytes, usage] : {std::tuple{&flow_[0], n * 8, patch_state},
                                      {&flow_[1], n * 8, patch_state},
                                      {&cost_[0], n * 4, patch_state},
                                      {&cost_[1], n * 4, patch_state},
                                      {&flow_b_, n * 8, storage},
                                      {&rgba_in_, n * 16, storage},
                                      {&rgba_out_, n * 16, storage}}) {
    auto b = gpu::Buffer::create(ctx_, bytes, usage);
    if (!b) return b.error();
    *buffer = std::move(b.value());
  }
  for (int i = 0; i < 2; ++i)
    for (auto [view, buffer, format] :
         {std::tuple{&flow_views_[i], &flow_[i], VK_FORMAT_R32G32_SFLOAT},
          {&cost_views_[i], &cost_[i], VK_FORMAT_R32_SFLOAT}}) {
      auto v = gpu::BufferView::create(ctx_, *buffer, format);
      if (!v) return v.error();
      *view = std::move(v.value());
    }
  for (auto* staging : {&luma_a_, &luma_b_}) {
    auto b = gpu::Buffer::create(ctx_, padded * 16, VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    if (!b) return b.error();
    *staging = std::move(b.value());
  }
  for (auto& [patch, p] : patchmatch_)
    if (auto s = write_patch_sets(p); !s) return s;
  concat_.descriptors().reset();
  remap_.descriptors().reset();
  auto cs = concat_.descriptors().allocate();
  if (!cs) return cs.error();
  concat_set_ = cs.value();
  gpu::DescriptorWriter()
      .buffer(0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, flow_[0].handle())
      .buffer(1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, flow_b_.handle())
      .buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, flow_[1].handle())
      .update(ctx_, concat_set_);
  auto rs = remap_.descriptors().allocate();
  if (!rs) return rs.error();
  remap_set_ = rs.value();
  gpu::DescriptorWriter()
      .buffer(0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, rgba_in_.handle())
      .buffer(1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, flow_[0].handle())
      .buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, rgba_out_.handle())
      .update(ctx_, remap_set_);
  width_ = w;
  height_ = h;
  return core::ok_status();
}

core::Result<FlowField> MotionKernels::patchmatch(const image::Image& a, const image::Image& b,
                                                  const PatchMatchOptions& o, double* gpu_ms) {
  if (auto s = validate(o); !s) return s.error();
  if (auto s = check_pair(a, b, "patchmatch"); !s) return s.error();
  if (auto s = ensure_size(a.width, a.height); !s) return s.error();
  // The pyramid is built and the offsets are doubled between levels on the host: their time
  // counts in gpu_ms with the passes', so that the flow's cost is all there.
  using clock = std::chrono::steady_clock;
  const auto since = [](clock::time_point t) {
    return std::chrono::duration<double, std::milli>(clock::now() - t).count();
  };
  const auto start = clock::now();
  const auto sizes = pyramid_sizes(o, a.width, a.height);
  const auto la = luma_pyramid(a, sizes), lb = luma_pyramid(b, sizes);
  double host_ms = since(start), passes_ms = 0;
  last_levels_.assign(sizes.size(), {});
  std::optional<FlowField> field;
  for (size_t l = sizes.size(); l-- > 0;) {
    const auto [w, h] = sizes[l];
    const auto level_start = clock::now();
    std::optional<FlowField> init;
    if (field) init = upsample_offsets(*field, w, h);
    double ms = 0;
    const bool subpixel = l == 0 && o.subpixel;
    auto f = patchmatch_level(la[l], lb[l], w, h, init ? &*init : nullptr, o, subpixel, &ms);
    if (!f) return f.error();
    const double level_ms = since(level_start);
    last_levels_[l] = {w, h, 1 + (init ? o.refine_steps : o.jump_steps) + (subpixel ? 1 : 0), ms,
                       std::max(0.0, level_ms - ms)};
    host_ms += last_levels_[l].host_ms;
    passes_ms += ms;
    field = std::move(f.value());
  }
  if (gpu_ms) *gpu_ms = passes_ms + host_ms;
  return std::move(*field);
}

core::Status MotionKernels::write_patch_sets(PatchMatchPipeline& p) {
  p.pipeline.descriptors().reset();
  for (int i = 0; i < 2; ++i) {
    auto s = p.pipeline.descriptors().allocate();
    if (!s) return s.error();
    p.sets[i] = s.value();
    gpu::DescriptorWriter()
        .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, luma_image_a_.view(), VK_IMAGE_LAYOUT_GENERAL)
        .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, luma_image_b_.view(), VK_IMAGE_LAYOUT_GENERAL)
        .texel_buffer(2, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, flow_views_[i].handle())
        .texel_buffer(3, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, cost_views_[i].handle())
        .buffer(4, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, flow_[1 - i].handle())
        .buffer(5, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, cost_[1 - i].handle())
        .update(ctx_, p.sets[i]);
  }
  return core::ok_status();
}

core::Result<MotionKernels::PatchMatchPipeline*> MotionKernels::patchmatch_pipeline(
    int radius, int stride, PatchPass pass) {
  const auto key = std::tuple{radius, stride, pass};
  if (auto it = patchmatch_.find(key); it != patchmatch_.end()) return &it->second;
  const gpu::DescriptorBinding six[6] = {gpu::storage_image(),  gpu::storage_image(),
                                         gpu::texel_buffer(),   gpu::texel_buffer(),
                                         gpu::storage_buffer(), gpu::storage_buffer()};
  const int32_t constants[3] = {radius, stride, int32_t(pass)};
  auto c = gpu::ComputePipeline::create(ctx_, shaders::patchmatch_comp, six, sizeof(PatchParams),
                                        2, constants);
  if (!c) return c.error();
  PatchMatchPipeline p;
  p.pipeline = std::move(c.value());
  if (auto s = write_patch_sets(p); !s) return s.error();
  return &patchmatch_.emplace(key, std::move(p)).first->second;
}

core::Result<FlowField> MotionKernels::patchmatch_level(const std::vector<float>& la,
                                                        const std::vector<float>& lb, int w, int h,
                                                        const FlowField* init,
                                                        const PatchMatchOptions& o, bool subpixel,
                                                        double* gpu_ms) {
  const int pad = o.patch_size / 2 + 1, stride = patch_stride_at(o, w);
  const int pw = w + 2 * pad, ph = h + 2 * pad;
  write_packed_luma(la, w, h, pad, stride, luma_a_);
  write_packed_luma(lb, w, h, pad, stride, luma_b_);
  if (init) write_flow(flow_[1], *init);
  gpu::FrameGraph g;
  const auto sa = g.import_buffer("luma_a_staging", luma_a_.handle());
  const auto sb = g.import_buffer("luma_b_staging", luma_b_.handle());
  const auto ra = g.import_image("luma_a", luma_image_a_.handle(), VK_IMAGE_ASPECT_COLOR_BIT);
  const auto rb = g.import_image("luma_b", luma_image_b_.handle(), VK_IMAGE_ASPECT_COLOR_BIT);
  g.add_pass("upload_luma",
             {{sa, Usage::transfer_src},
              {sb, Usage::transfer_src},
              {ra, Usage::transfer_dst},
              {rb, Usage::transfer_dst}},
             [this, pw, ph](VkCommandBuffer cmd) {
               copy_luma(cmd, luma_a_, luma_image_a_, pw, ph);
               copy_luma(cmd, luma_b_, luma_image_b_, pw, ph);
             });
  const gpu::ResourceId flows[2] = {g.import_buffer("flow_0", flow_[0].handle()),
                                    g.import_buffer("flow_1", flow_[1].handle())};
  const gpu::ResourceId costs[2] = {g.import_buffer("cost_0", cost_[0].handle()),
                                    g.import_buffer("cost_1", cost_[1].handle())};
  // Step -1 initialises flow_[0] (through set 1, which writes index 0, and reads the start
  // offsets from flow_[1]); steps then ping-pong; the subpixel refinement is one more pass.
  const int steps = init ? o.refine_steps : o.jump_steps;
  int current = 0;
  const int last = steps + (subpixel ? 1 : 0);
  for (int step = -1; step < last; ++step) {
    const int from = step < 0 ? 1 : current;
    const bool search = step >= 0 && step < steps;
    const PatchMatchStep s = patchmatch_step(o, w, h, init == nullptr, std::max(step, 0));
    const PatchParams p{w, h, search ? s.jump : 0, search ? s.search : 0, std::max(step, 0),
                        o.seed};
    const PatchPass pass = step < 0 ? (init ? PatchPass::init_from_flow : PatchPass::init_at_zero)
                           : search ? PatchPass::search
                                    : PatchPass::subpixel;
    auto pipeline = patchmatch_pipeline(o.patch_size / 2, stride, pass);
    if (!pipeline) return pipeline.error();
    std::vector<gpu::Access> access = {{ra, Usage::compute_read},
                                       {rb, Usage::compute_read},
                                       {flows[1 - from], Usage::compute_write},
                                       {costs[1 - from], Usage::compute_write}};
    if (step >= 0 || init) access.push_back({flows[from], Usage::compute_read});
    if (step >= 0) access.push_back({costs[from], Usage::compute_read});
    g.add_pass("patchmatch", access, [p, from, pm = pipeline.value()](VkCommandBuffer cmd) {
      pm->pipeline.dispatch(cmd, pm->sets[from], &p, sizeof p, uint32_t(p.width),
                            uint32_t(p.height), 8, 8);
    });
    current = 1 - from;
  }
  g.mark_output(flows[current], Usage::host_read);
  auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
  if (!ms) return ms.error();
  if (gpu_ms) *gpu_ms = ms.value();
  return read_flow(flow_[current], w, h);
}

core::Result<FlowField> MotionKernels::concatenate(const FlowField& ab, const FlowField& bc,
                                                   double* gpu_ms) {
  if (auto s = check_flow(ab, ab.width, ab.height, "flow concatenation"); !s) return s.error();
  if (auto s = check_flow(bc, ab.width, ab.height, "flow concatenation"); !s) return s.error();
  if (auto s = ensure_size(ab.width, ab.height); !s) return s.error();
  write_flow(flow_[0], ab);
  write_flow(flow_b_, bc);
  gpu::FrameGraph g;
  const auto r_ab = g.import_buffer("flow_ab", flow_[0].handle());
  const auto r_bc = g.import_buffer("flow_bc", flow_b_.handle());
  const auto r_ac = g.import_buffer("flow_ac", flow_[1].handle());
  const SizeParams p{ab.width, ab.height};
  g.add_pass(
      "flow_concat",
      {{r_ab, Usage::compute_read}, {r_bc, Usage::compute_read}, {r_ac, Usage::compute_write}},
      [this, p](VkCommandBuffer cmd) {
        concat_.dispatch(cmd, concat_set_, &p, sizeof p, uint32_t(p.width), uint32_t(p.height), 8,
                         8);
      });
  g.mark_output(r_ac, Usage::host_read);
  auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
  if (!ms) return ms.error();
  if (gpu_ms) *gpu_ms = ms.value();
  return read_flow(flow_[1], ab.width, ab.height);
}

core::Result<image::Image> MotionKernels::remap(const image::Image& src, const FlowField& flow,
                                                double* gpu_ms) {
  if (auto s = check_image(src, "remap"); !s) return s.error();
  if (auto s = check_flow(flow, src.width, src.height, "remap"); !s) return s.error();
  if (auto s = ensure_size(src.width, src.height); !s) return s.error();
  const size_t n = size_t(src.width) * src.height;
  std::vector<float> rgba(n * 4);
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 4; ++c)
      rgba[i * 4 + c] = c < 3 ? src.pixels[i * src.channels + std::min(c, src.channels - 1)] : 1.0f;
  rgba_in_.write(rgba.data(), rgba.size() * sizeof(float));
  write_flow(flow_[0], flow);
  gpu::FrameGraph g;
  const auto r_in = g.import_buffer("remap_in", rgba_in_.handle());
  const auto r_flow = g.import_buffer("remap_flow", flow_[0].handle());
  const auto r_out = g.import_buffer("remap_out", rgba_out_.handle());
  const SizeParams p{src.width, src.height};
  g.add_pass(
      "flow_remap",
      {{r_in, Usage::compute_read}, {r_flow, Usage::compute_read}, {r_out, Usage::compute_write}},
      [this, p](VkCommandBuffer cmd) {
        remap_.dispatch(cmd, remap_set_, &p, sizeof p, uint32_t(p.width), uint32_t(p.height), 8, 8);
      });
  g.mark_output(r_out, Usage::host_read);
  auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
  if (!ms) return ms.error();
  if (gpu_ms) *gpu_ms = ms.value();
  image::Image out(src.width, src.height, 4);
  std::memcpy(out.pixels.data(), rgba_out_.mapped(), n * 4 * sizeof(float));
  return out;
}

}  // namespace mrfs::motion
