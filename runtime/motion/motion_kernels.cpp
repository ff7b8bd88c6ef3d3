#include "runtime/motion/motion_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstring>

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
  int32_t radius;
  int32_t jump;
  int32_t search;
  int32_t step;
  uint32_t seed;
  int32_t mode;  // 0 step, 1 init, 2 subpixel
};
struct SizeParams {
  int32_t width, height;
};

constexpr VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;

gpu::DescriptorBinding storage_buffer() {
  return {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_SHADER_STAGE_COMPUTE_BIT};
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
  if (o.jump_steps < 1 || o.jump_steps > 64)
    return make_error("patchmatch: jump_steps must be 1..64");
  if (o.search_radius < 0 || o.search_radius > 4096)
    return make_error("patchmatch: search_radius must be 0..4096");
  return core::ok_status();
}

int jump_length(int width, int height, int step) {
  int longest = 1;
  while (longest * 2 <= std::max(width, height) / 2) longest *= 2;
  return std::max(1, longest >> std::min(step, 30));
}

int search_radius(const PatchMatchOptions& o, int step) {
  return o.search_radius == 0 ? 0 : std::max(1, o.search_radius >> std::min(step / 2, 30));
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
  const gpu::DescriptorBinding six[6] = {storage_buffer(), storage_buffer(), storage_buffer(),
                                         storage_buffer(), storage_buffer(), storage_buffer()};
  const gpu::DescriptorBinding three[3] = {storage_buffer(), storage_buffer(), storage_buffer()};
  auto p =
      gpu::ComputePipeline::create(ctx_, shaders::patchmatch_comp, six, sizeof(PatchParams), 2);
  if (!p) return p.error();
  patchmatch_ = std::move(p.value());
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
  for (auto [buffer, bytes] : {std::pair{&luma_a_, n * 4},
                               {&luma_b_, n * 4},
                               {&flow_[0], n * 8},
                               {&flow_[1], n * 8},
                               {&cost_[0], n * 4},
                               {&cost_[1], n * 4},
                               {&flow_b_, n * 8},
                               {&rgba_in_, n * 16},
                               {&rgba_out_, n * 16}}) {
    auto b = gpu::Buffer::create(ctx_, bytes, storage);
    if (!b) return b.error();
    *buffer = std::move(b.value());
  }
  patchmatch_.descriptors().reset();
  concat_.descriptors().reset();
  remap_.descriptors().reset();
  for (int i = 0; i < 2; ++i) {
    auto s = patchmatch_.descriptors().allocate();
    if (!s) return s.error();
    patch_sets_[i] = s.value();  // reads flow_[i], cost_[i]; writes flow_[1 - i], cost_[1 - i]
    gpu::DescriptorWriter()
        .buffer(0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, luma_a_.handle())
        .buffer(1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, luma_b_.handle())
        .buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, flow_[i].handle())
        .buffer(3, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, cost_[i].handle())
        .buffer(4, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, flow_[1 - i].handle())
        .buffer(5, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, cost_[1 - i].handle())
        .update(ctx_, patch_sets_[i]);
  }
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
  const int w = a.width, h = a.height;
  if (auto s = ensure_size(w, h); !s) return s.error();
  const std::vector<float> la = luma(a), lb = luma(b);
  luma_a_.write(la.data(), la.size() * sizeof(float));
  luma_b_.write(lb.data(), lb.size() * sizeof(float));
  gpu::FrameGraph g;
  const auto ra = g.import_buffer("luma_a", luma_a_.handle());
  const auto rb = g.import_buffer("luma_b", luma_b_.handle());
  const gpu::ResourceId flows[2] = {g.import_buffer("flow_0", flow_[0].handle()),
                                    g.import_buffer("flow_1", flow_[1].handle())};
  const gpu::ResourceId costs[2] = {g.import_buffer("cost_0", cost_[0].handle()),
                                    g.import_buffer("cost_1", cost_[1].handle())};
  // Step -1 initialises flow_[0] (through set 1, which writes index 0); steps then ping-pong;
  // the subpixel refinement is one more pass.
  int current = 0;
  const int last = o.jump_steps + (o.subpixel ? 1 : 0);
  for (int step = -1; step < last; ++step) {
    const int from = step < 0 ? 1 : current;
    const bool search = step >= 0 && step < o.jump_steps;
    const PatchParams p{w,
                        h,
                        o.patch_size / 2,
                        search ? jump_length(w, h, step) : 0,
                        search ? search_radius(o, step) : 0,
                        std::max(step, 0),
                        o.seed,
                        step < 0 ? 1
                        : search ? 0
                                 : 2};
    std::vector<gpu::Access> access = {{ra, Usage::compute_read},
                                       {rb, Usage::compute_read},
                                       {flows[1 - from], Usage::compute_write},
                                       {costs[1 - from], Usage::compute_write}};
    if (step >= 0) {
      access.push_back({flows[from], Usage::compute_read});
      access.push_back({costs[from], Usage::compute_read});
    }
    g.add_pass("patchmatch", access, [this, p, from](VkCommandBuffer cmd) {
      patchmatch_.dispatch(cmd, patch_sets_[from], &p, sizeof p, uint32_t(p.width),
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
