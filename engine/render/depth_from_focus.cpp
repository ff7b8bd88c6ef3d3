#include "engine/render/depth_from_focus.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/vec2.hpp>

#include "engine/gpu/frame_graph.h"
#include "shaders/dff_box_rows_comp.h"
#include "shaders/dff_edge_rows_comp.h"
#include "shaders/dff_estimate_comp.h"
#include "shaders/dff_fill_comp.h"
#include "shaders/dff_luma_comp.h"
#include "shaders/dff_measure_comp.h"
#include "shaders/dff_seed_comp.h"

namespace mrfs::render {
using core::make_error;
using gpu::Usage;

namespace {
constexpr int max_images = 64;  // dff_estimate.comp's array

struct LumaParams {
  glm::ivec2 size;
};
struct MeasureParams {
  glm::ivec2 size;
  int32_t images;
};
struct RowParams {
  glm::ivec2 size;
  int32_t images, window;
};
struct EstimateParams {
  glm::ivec2 size;
  int32_t images, window;
  float noise_floor;
};
struct EdgeRowParams {
  glm::ivec2 size;
  int32_t edge_radius;
  float min_confidence;
};
struct SeedParams {
  glm::ivec2 size;
  int32_t edge_radius;
  float min_confidence, max_step_D;
};
struct FillParams {
  glm::ivec2 size;
  int32_t step_px;
  float inv_two_sigma_sq;
};
}  // namespace

double DepthFromFocusResult::confident_fraction() const {
  if (kept.empty()) return 0;
  const auto n = std::count_if(kept.pixels.begin(), kept.pixels.end(), [](float k) { return k > 0; });
  return double(n) / double(kept.pixels.size());
}

core::Status validate_depth_from_focus(const image::FocalStack& stack,
                                       const DepthFromFocusOptions& o) {
  if (stack.size() < 2 || stack.focus_D.size() != stack.size())
    return make_error("depth from focus needs a focal stack of at least two images with a focus "
                      "distance each, got " + std::to_string(stack.size()) + " images");
  if (stack.size() > size_t(max_images))
    return make_error("depth from focus takes at most " + std::to_string(max_images) +
                      " focal images, got " + std::to_string(stack.size()));
  const image::Image& first = stack.images[0];
  for (size_t i = 0; i < stack.size(); ++i) {
    const image::Image& img = stack.images[i];
    if (img.width != first.width || img.height != first.height || img.channels < 3)
      return make_error("focal image " + std::to_string(i) + " is " + std::to_string(img.width) +
                        "x" + std::to_string(img.height) + "x" + std::to_string(img.channels) +
                        ", not RGB(A) of " + std::to_string(first.width) + "x" +
                        std::to_string(first.height));
    if (!std::isfinite(stack.focus_D[i]) || stack.focus_D[i] < 0)
      return make_error("focal image " + std::to_string(i) + " has focus distance " +
                        std::to_string(stack.focus_D[i]) + " D");
    for (size_t j = 0; j < i; ++j)
      if (std::abs(stack.focus_D[i] - stack.focus_D[j]) < 1e-6)
        return make_error("focal images " + std::to_string(j) + " and " + std::to_string(i) +
                          " have the same focus distance " + std::to_string(stack.focus_D[i]) +
                          " D");
  }
  if (o.window_px < 0 || o.window_px > 32)
    return make_error("depth from focus window must be 0-32 px, got " +
                      std::to_string(o.window_px));
  if (!(o.noise_per_px > 0) || !(o.fill_sigma > 0) || o.fill_passes < 0 || o.fill_passes > 16 ||
      !(o.min_confidence >= 0 && o.min_confidence <= 1))
    return make_error("depth from focus options out of range (noise floor and sigma > 0, fill "
                      "passes 0-16, minimum confidence 0-1)");
  return core::ok_status();
}

core::Result<std::unique_ptr<DepthFromFocus>> DepthFromFocus::create(gpu::Context& ctx) {
  std::unique_ptr<DepthFromFocus> d(new DepthFromFocus(ctx));
  if (auto s = d->init(); !s) return s.error();
  return d;
}

DepthFromFocus::~DepthFromFocus() {
  vkDeviceWaitIdle(ctx_.device());
}

core::Status DepthFromFocus::init() {
  const gpu::DescriptorBinding img{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_SHADER_STAGE_COMPUTE_BIT};
  const gpu::DescriptorBinding buf{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_SHADER_STAGE_COMPUTE_BIT};
  const gpu::DescriptorBinding two[2] = {img, img};
  const gpu::DescriptorBinding estimate[5] = {img, img, img, img, buf};
  const gpu::DescriptorBinding fill[3] = {img, img, img};
  const gpu::DescriptorBinding three[3] = {img, img, img};
  const gpu::DescriptorBinding seed[5] = {img, img, img, img, img};
  const gpu::ComputePipelineSpec specs[] = {
      {&luma_, shaders::dff_luma_comp, two, sizeof(LumaParams)},
      {&measure_, shaders::dff_measure_comp, two, sizeof(MeasureParams)},
      {&rows_, shaders::dff_box_rows_comp, two, sizeof(RowParams)},
      {&estimate_, shaders::dff_estimate_comp, estimate, sizeof(EstimateParams)},
      {&edge_rows_, shaders::dff_edge_rows_comp, three, sizeof(EdgeRowParams)},
      {&seed_, shaders::dff_seed_comp, seed, sizeof(SeedParams)},
      {&fill_, shaders::dff_fill_comp, fill, sizeof(FillParams)},
  };
  if (auto s = gpu::create_compute_pipelines(ctx_, specs, 4); !s) return s;
  auto ts = gpu::TimestampQueries::create(ctx_, 2);
  if (!ts) return ts.error();
  timestamps_ = std::move(ts.value());
  return core::ok_status();
}

core::Status DepthFromFocus::ensure_images(int width, int height, int images) {
  const auto w = uint32_t(width), h = uint32_t(height), rows = h * uint32_t(images);
  if (captured_.width() == w && captured_.height() == rows) return core::ok_status();
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical_device(), &props);
  if (rows > props.limits.maxImageDimension2D)
    return make_error(std::to_string(images) + " focal images of " + std::to_string(height) +
                      " rows do not fit the device's largest image (" +
                      std::to_string(props.limits.maxImageDimension2D) + " px)");
  vkDeviceWaitIdle(ctx_.device());
  const VkImageUsageFlags usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT |
                                  VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  struct Spec {
    gpu::Image2D* image;
    uint32_t rows;
    VkFormat format;
  };
  const Spec specs[] = {
      {&captured_, rows, VK_FORMAT_R32G32B32A32_SFLOAT},
      {&luma_img_, rows, VK_FORMAT_R32_SFLOAT},
      {&measure_img_, rows, VK_FORMAT_R32_SFLOAT},
      {&row_sums_, rows, VK_FORMAT_R32_SFLOAT},
      {&estimate_img_, h, VK_FORMAT_R32G32B32A32_SFLOAT},
      {&guide_, h, VK_FORMAT_R32G32B32A32_SFLOAT},
      {&state_[0], h, VK_FORMAT_R32G32B32A32_SFLOAT},
      {&state_[1], h, VK_FORMAT_R32G32B32A32_SFLOAT},
  };
  for (const Spec& s : specs) {
    auto image = gpu::Image2D::create(ctx_, w, s.rows, s.format, usage);
    if (!image) return image.error();
    *s.image = std::move(image.value());
  }
  return core::ok_status();
}

core::Result<DepthFromFocusResult> DepthFromFocus::estimate(const image::FocalStack& stack,
                                                            const DepthFromFocusOptions& o) {
  if (auto s = validate_depth_from_focus(stack, o); !s) return s.error();
  const int w = stack.images[0].width, h = stack.images[0].height, n = int(stack.size());
  if (auto s = ensure_images(w, h, n); !s) return s.error();
  std::vector<image::Image> rgba;  // stacked vertically into one atlas
  for (const image::Image& img : stack.images) rgba.push_back(image::to_rgba(img));
  if (auto s = gpu::upload(ctx_, captured_, image::tile(rgba, 1, 0, 0.0f), VK_IMAGE_LAYOUT_GENERAL);
      !s)
    return s.error();
  std::vector<float> focus(stack.focus_D.begin(), stack.focus_D.end());
  vkDeviceWaitIdle(ctx_.device());
  auto buffer =
      gpu::Buffer::create(ctx_, focus.size() * sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  if (!buffer) return buffer.error();
  focus_ = std::move(buffer.value());
  focus_.write(focus.data(), focus.size() * sizeof(float));

  for (auto* p : {&luma_, &measure_, &rows_, &estimate_, &edge_rows_, &seed_, &fill_})
    p->descriptors().reset();
  auto allocate = [](gpu::ComputePipeline& p) {
    auto set = p.descriptors().allocate();
    MRFS_ASSERT(set, "depth-from-focus descriptor sets exhausted");
    return set.value();
  };
  const auto S = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
  const auto G = VK_IMAGE_LAYOUT_GENERAL;
  const VkDescriptorSet luma_set = allocate(luma_), measure_set = allocate(measure_),
                        rows_set = allocate(rows_),
                        estimate_set = allocate(estimate_), seed_set = allocate(seed_),
                        edge_rows_set = allocate(edge_rows_);
  const VkDescriptorSet fill_sets[2] = {allocate(fill_), allocate(fill_)};
  gpu::DescriptorWriter().image(0, S, captured_.view(), G).image(1, S, luma_img_.view(), G)
      .update(ctx_, luma_set);
  gpu::DescriptorWriter().image(0, S, luma_img_.view(), G).image(1, S, measure_img_.view(), G)
      .update(ctx_, measure_set);
  gpu::DescriptorWriter().image(0, S, measure_img_.view(), G).image(1, S, row_sums_.view(), G)
      .update(ctx_, rows_set);
  gpu::DescriptorWriter()
      .image(0, S, row_sums_.view(), G)
      .image(1, S, captured_.view(), G)
      .image(2, S, estimate_img_.view(), G)
      .image(3, S, guide_.view(), G)
      .buffer(4, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, focus_.handle())
      .update(ctx_, estimate_set);
  // The row spans reuse the luma and measure atlases, which the estimate no longer needs.
  gpu::DescriptorWriter()
      .image(0, S, estimate_img_.view(), G)
      .image(1, S, luma_img_.view(), G)
      .image(2, S, measure_img_.view(), G)
      .update(ctx_, edge_rows_set);
  gpu::DescriptorWriter()
      .image(0, S, estimate_img_.view(), G)
      .image(1, S, state_[0].view(), G)
      .image(2, S, state_[1].view(), G)
      .image(3, S, luma_img_.view(), G)
      .image(4, S, measure_img_.view(), G)
      .update(ctx_, seed_set);
  for (int i = 0; i < 2; ++i)
    gpu::DescriptorWriter()
        .image(0, S, state_[i].view(), G)
        .image(1, S, guide_.view(), G)
        .image(2, S, state_[1 - i].view(), G)
        .update(ctx_, fill_sets[i]);

  // One submit: luma, focus measure, row sums, the estimate, which estimates are kept (the
  // seed of both fill states), and the fill passes.
  gpu::FrameGraph g;
  auto general = [&](const char* name, const gpu::Image2D& image) {
    return g.import_image(name, image.handle(), image.aspect(), G);
  };
  const auto captured = general("captured", captured_);
  const auto luma = g.import_image("luma", luma_img_.handle(), luma_img_.aspect());
  const auto measure = g.import_image("measure", measure_img_.handle(), measure_img_.aspect());
  const auto rows = g.import_image("row_sums", row_sums_.handle(), row_sums_.aspect());
  const auto estimate = g.import_image("estimate", estimate_img_.handle(), estimate_img_.aspect());
  const auto guide = g.import_image("guide", guide_.handle(), guide_.aspect());
  const MeasureParams mp{{w, h}, n};
  const RowParams rp{{w, h}, n, o.window_px};
  const float window_area = float((2 * o.window_px + 1) * (2 * o.window_px + 1));
  const EstimateParams ep{{w, h}, n, o.window_px, o.noise_per_px * window_area};
  const LumaParams lp{{w, h * n}};
  g.add_pass("dff_luma", {{captured, Usage::compute_read}, {luma, Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               luma_.dispatch(cmd, luma_set, &lp, sizeof lp, uint32_t(w), uint32_t(h * n), 8, 8);
             });
  g.add_pass("dff_measure", {{luma, Usage::compute_read}, {measure, Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               measure_.dispatch(cmd, measure_set, &mp, sizeof mp, uint32_t(w), uint32_t(h * n),
                                 8, 8);
             });
  g.add_pass("dff_rows", {{measure, Usage::compute_read}, {rows, Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               rows_.dispatch(cmd, rows_set, &rp, sizeof rp, uint32_t(w), uint32_t(h * n), 8, 8);
             });
  g.add_pass("dff_estimate",
             {{rows, Usage::compute_read},
              {captured, Usage::compute_read},
              {estimate, Usage::compute_write},
              {guide, Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               estimate_.dispatch(cmd, estimate_set, &ep, sizeof ep, uint32_t(w), uint32_t(h), 8,
                                  8);
             });
  gpu::ResourceId states[2] = {g.import_image("state_a", state_[0].handle(), state_[0].aspect()),
                                g.import_image("state_b", state_[1].handle(), state_[1].aspect())};
  const EdgeRowParams erp{{w, h}, o.edge_radius_px, o.min_confidence};
  g.add_pass("dff_edge_rows",
             {{estimate, Usage::compute_read},
              {luma, Usage::compute_write},
              {measure, Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               edge_rows_.dispatch(cmd, edge_rows_set, &erp, sizeof erp, uint32_t(w), uint32_t(h),
                                   8, 8);
             });
  const SeedParams sp{{w, h}, o.edge_radius_px, o.min_confidence, o.max_step_D};
  g.add_pass("dff_seed",
             {{estimate, Usage::compute_read},
              {luma, Usage::compute_read},
              {measure, Usage::compute_read},
              {states[0], Usage::compute_write},
              {states[1], Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               seed_.dispatch(cmd, seed_set, &sp, sizeof sp, uint32_t(w), uint32_t(h), 8, 8);
             });
  std::vector<FillParams> params;
  for (int k = 0; k < o.fill_passes; ++k)
    params.push_back({{w, h}, 1 << k, 1.0f / (2.0f * o.fill_sigma * o.fill_sigma)});
  for (int k = 0; k < o.fill_passes; ++k) {
    const int from = k % 2;
    g.add_pass("dff_fill",
               {{states[from], Usage::compute_read},
                {guide, Usage::compute_read},
                {states[1 - from], Usage::compute_read_write}},
               [&, k, from](VkCommandBuffer cmd) {
                 fill_.dispatch(cmd, fill_sets[from], &params[size_t(k)], sizeof(FillParams),
                                uint32_t(w), uint32_t(h), 8, 8);
               });
  }
  const int result = o.fill_passes % 2;
  g.mark_output(estimate, Usage::compute_read_write);
  g.mark_output(guide, Usage::compute_read_write);
  g.mark_output(states[0], Usage::compute_read_write);
  g.mark_output(states[1], Usage::compute_read_write);
  auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
  if (!ms) return ms.error();
  DepthFromFocusResult out;
  out.gpu_ms = ms.value();
  auto est = gpu::download(ctx_, estimate_img_, G);
  if (!est) return est.error();
  out.confidence = image::Image(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) out.confidence.at(x, y, 0) = est.value().at(x, y, 1);
  auto filled = gpu::download(ctx_, state_[result], G);
  if (!filled) return filled.error();
  out.depth_D = image::Image(w, h, 1);
  out.kept = image::Image(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float* s = &filled.value().pixels[filled.value().index(x, y, 0)];
      out.depth_D.at(x, y, 0) = s[1] > 0 ? s[0] : 0.0f;
      out.kept.at(x, y, 0) = s[2];
    }
  auto aif = gpu::download(ctx_, guide_, G);
  if (!aif) return aif.error();
  out.all_in_focus = std::move(aif.value());
  return out;
}

}  // namespace mrfs::render
