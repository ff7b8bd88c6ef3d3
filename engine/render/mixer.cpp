#include "engine/render/mixer.h"

#include <algorithm>
#include <cmath>

#include <glm/vec2.hpp>

#include "engine/gpu/frame_graph.h"
#include "engine/render/focal_stack.h"
#include "shaders/mix_comp.h"
#include "shaders/mix_reach_comp.h"

namespace mrfs::render {
using core::make_error;
using gpu::Usage;

namespace {
constexpr int radius_steps_per_px = 16;  // mix.comp quantizes PSF radii to 1/16 px

struct ReachParams {
  glm::ivec2 size, direction;
  int32_t reach;
};
struct MixParams {
  glm::ivec2 size;
  int32_t image_index, mode;
  float focus_D, coc_px_per_D, tolerance_D;
  int32_t reach;
};

// The whole-pixel reach of the widest PSF of any real pixel (depths lo_D..hi_D) at focus_D.
int psf_reach(const optics::LensModel& lens, float lo_D, float hi_D, double focus_D) {
  const double defocus = std::max(std::abs(lo_D - focus_D), std::abs(hi_D - focus_D));
  const double radius = std::max(0.5, coc_radius_px(lens, focus_D, focus_D + defocus));
  return std::max(1, int(std::ceil(radius + 0.5)));
}
}  // namespace

const char* mix_mode_name(scene::MixMode mode) {
  switch (mode) {
    case scene::MixMode::over: return "over";
    case scene::MixMode::phantom: return "phantom";
    case scene::MixMode::paper: return "paper";
  }
  return "?";
}

bool mix_uses_depth(scene::MixMode mode) { return mode != scene::MixMode::over; }

std::vector<float> psf_normalizers(double max_radius_px) {
  const int steps = int(std::ceil(std::max(0.0, max_radius_px - 0.5) * radius_steps_per_px)) + 1;
  std::vector<float> inv(static_cast<size_t>(steps));
  for (int k = 0; k < steps; ++k) {
    const double r = 0.5 + double(k) / radius_steps_per_px;
    const int n = int(std::ceil(r + 0.5));
    double sum = 0;
    for (int dy = -n; dy <= n; ++dy)
      for (int dx = -n; dx <= n; ++dx)
        sum += std::clamp(r + 0.5 - std::sqrt(double(dx * dx + dy * dy)), 0.0, 1.0);
    inv[size_t(k)] = float(1.0 / sum);
  }
  return inv;
}

core::Status validate(const MixInputs& in, scene::MixMode mode) {
  if (!in.rendered || !in.captured) return make_error("mixing needs a rendered and a captured stack");
  const image::FocalStack& r = *in.rendered;
  const image::FocalStack& c = *in.captured;
  if (r.size() == 0) return make_error("the rendered focal stack is empty");
  if (r.size() != c.size() || r.focus_D.size() != r.size() || c.focus_D.size() != c.size())
    return make_error("the rendered stack has " + std::to_string(r.size()) +
                      " images, the captured one " + std::to_string(c.size()));
  const int w = r.images[0].width, h = r.images[0].height;
  for (size_t i = 0; i < r.size(); ++i) {
    if (std::abs(r.focus_D[i] - c.focus_D[i]) > 1e-4)
      return make_error("focal image " + std::to_string(i) + " is rendered at " +
                        std::to_string(r.focus_D[i]) + " D but captured at " +
                        std::to_string(c.focus_D[i]) + " D");
    if (r.images[i].width != w || r.images[i].height != h || r.images[i].channels != 4)
      return make_error("rendered focal image " + std::to_string(i) + " is not RGBA of " +
                        std::to_string(w) + "x" + std::to_string(h));
    if (c.images[i].width != w || c.images[i].height != h || c.images[i].channels < 3)
      return make_error("captured focal image " + std::to_string(i) + " is " +
                        std::to_string(c.images[i].width) + "x" +
                        std::to_string(c.images[i].height) + "x" +
                        std::to_string(c.images[i].channels) + ", not RGB(A) of the rendered " +
                        std::to_string(w) + "x" + std::to_string(h));
  }
  if (!mix_uses_depth(mode)) return core::ok_status();
  if (!in.virtual_depth_D || in.virtual_depth_D->size() != r.size())
    return make_error(
        "mixing with real depth needs the virtual depth of every focal image (an MPI method: "
        "FocalStackSettings.method five or stereo)");
  for (size_t i = 0; i < r.size(); ++i) {
    const image::Image& d = (*in.virtual_depth_D)[i];
    if (d.width != w || d.height != h || d.channels != 1)
      return make_error("virtual depth " + std::to_string(i) + " is not one channel of " +
                        std::to_string(w) + "x" + std::to_string(h));
  }
  if (!in.real_depth_D || in.real_depth_D->empty())
    return make_error(std::string("mix mode ") + mix_mode_name(mode) + " needs a real depth map");
  if (!(in.lens.aperture_m > 0) || !std::isfinite(in.lens.aperture_m))
    return make_error("mixing needs the rig camera's aperture (RigCamera.aperture_mm > 0)");
  return check_real_depth(*in.real_depth_D, w, h);
}

core::Result<std::unique_ptr<Mixer>> Mixer::create(gpu::Context& ctx) {
  std::unique_ptr<Mixer> m(new Mixer(ctx));
  if (auto s = m->init(); !s) return s.error();
  return m;
}

Mixer::~Mixer() {
  vkDeviceWaitIdle(ctx_.device());
}

core::Status Mixer::init() {
  const gpu::DescriptorBinding img{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_SHADER_STAGE_COMPUTE_BIT};
  const gpu::DescriptorBinding norms = gpu::storage_texel_buffer();
  const gpu::DescriptorBinding bindings[6] = {img, img, img, img, norms, img};
  auto p = gpu::ComputePipeline::create(ctx_, shaders::mix_comp, bindings, sizeof(MixParams), 4);
  if (!p) return p.error();
  mix_ = std::move(p.value());
  const gpu::DescriptorBinding two[2] = {img, img};
  auto r = gpu::ComputePipeline::create(ctx_, shaders::mix_reach_comp, two, sizeof(ReachParams), 4);
  if (!r) return r.error();
  reach_ = std::move(r.value());
  auto ts = gpu::TimestampQueries::create(ctx_, 2);
  if (!ts) return ts.error();
  timestamps_ = std::move(ts.value());
  return core::ok_status();
}

core::Status Mixer::ensure_images(int width, int height, int images) {
  const auto w = uint32_t(width), h = uint32_t(height) * uint32_t(images);
  if (mixed_.width() == w && mixed_.height() == h) return core::ok_status();
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical_device(), &props);
  if (h > props.limits.maxImageDimension2D)
    return make_error(std::to_string(images) + " focal images of " + std::to_string(height) +
                      " rows do not fit the device's largest image (" +
                      std::to_string(props.limits.maxImageDimension2D) + " px)");
  const VkImageUsageFlags in = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  struct Spec {
    gpu::Image2D* image;
    uint32_t rows;
    VkFormat format;
    VkImageUsageFlags usage;
  };
  const Spec specs[] = {
      {&rendered_, h, VK_FORMAT_R32G32B32A32_SFLOAT, in},
      {&virtual_depth_, h, VK_FORMAT_R32_SFLOAT, in},
      {&real_depth_, uint32_t(height), VK_FORMAT_R32_SFLOAT, in},
      {&nearest_rows_, uint32_t(height), VK_FORMAT_R32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT},
      {&nearest_, uint32_t(height), VK_FORMAT_R32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT},
      {&mixed_, h, VK_FORMAT_R32G32B32A32_SFLOAT, in | VK_IMAGE_USAGE_TRANSFER_SRC_BIT},
  };
  vkDeviceWaitIdle(ctx_.device());
  for (const Spec& s : specs) {
    auto image = gpu::Image2D::create(ctx_, w, s.rows, s.format, s.usage);
    if (!image) return image.error();
    *s.image = std::move(image.value());
  }
  return core::ok_status();
}

core::Result<MixedStack> Mixer::mix(const MixInputs& in, scene::MixMode mode) {
  if (auto s = validate(in, mode); !s) return s.error();
  const image::FocalStack& r = *in.rendered;
  const int w = r.images[0].width, h = r.images[0].height, n = int(r.size());
  if (auto s = ensure_images(w, h, n); !s) return s.error();
  const bool uses_depth = mix_uses_depth(mode);
  const image::Image none(w, h, 1);
  const std::vector<image::Image> no_depths(size_t(n), none);
  // Each stack one image below the other.
  if (auto s = gpu::upload_atlas(ctx_, rendered_, r.images, 1, VK_IMAGE_LAYOUT_GENERAL); !s)
    return s.error();
  // The captured stack (RGB, alpha 1 on the GPU) goes straight into the output: pixels without
  // virtual content keep it.
  if (auto s = gpu::upload_atlas(ctx_, mixed_, in.captured->images, 1, VK_IMAGE_LAYOUT_GENERAL);
      !s)
    return s.error();
  if (auto s = gpu::upload_atlas(ctx_, virtual_depth_, uses_depth ? *in.virtual_depth_D : no_depths,
                                 1, VK_IMAGE_LAYOUT_GENERAL);
      !s)
    return s.error();
  if (auto s = gpu::upload(ctx_, real_depth_, uses_depth ? *in.real_depth_D : none,
                           VK_IMAGE_LAYOUT_GENERAL);
      !s)
    return s.error();

  std::vector<MixParams> params;
  int widest_reach = 1;
  const float coc_px_per_D = float(coc_radius_px(in.lens, 0.0, 1.0));
  float lo_D = 0, hi_D = 0;
  if (uses_depth) {
    const auto [lo, hi] =
        std::minmax_element(in.real_depth_D->pixels.begin(), in.real_depth_D->pixels.end());
    lo_D = *lo, hi_D = *hi;
  }
  for (int i = 0; i < n; ++i) {
    const double focus = r.focus_D[size_t(i)];
    const int reach = uses_depth ? psf_reach(in.lens, lo_D, hi_D, focus) : 1;
    widest_reach = std::max(widest_reach, reach);
    params.push_back({{w, h}, i, int32_t(mode), float(focus), coc_px_per_D,
                      float(in.tolerance_D), reach});
  }
  const std::vector<float> norms = psf_normalizers(widest_reach - 0.5);
  vkDeviceWaitIdle(ctx_.device());
  auto buffer = gpu::Buffer::create(ctx_, norms.size() * sizeof(float),
                                    VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT);
  if (!buffer) return buffer.error();
  norm_texels_ = gpu::BufferView();  // before the buffer it views
  norms_ = std::move(buffer.value());
  norms_.write(norms.data(), norms.size() * sizeof(float));
  auto norm_texels = gpu::BufferView::create(ctx_, norms_, VK_FORMAT_R32_SFLOAT);
  if (!norm_texels) return norm_texels.error();
  norm_texels_ = std::move(norm_texels.value());
  mix_.descriptors().reset();
  reach_.descriptors().reset();
  auto set = mix_.descriptors().allocate();
  auto rows_set = reach_.descriptors().allocate();
  auto columns_set = reach_.descriptors().allocate();
  if (!set || !rows_set || !columns_set) return make_error("out of mixing descriptor sets");
  gpu::DescriptorWriter()
      .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, real_depth_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, nearest_rows_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .update(ctx_, rows_set.value());
  gpu::DescriptorWriter()
      .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, nearest_rows_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, nearest_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .update(ctx_, columns_set.value());
  gpu::DescriptorWriter()
      .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, rendered_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, virtual_depth_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(2, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, real_depth_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(3, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, mixed_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .texel_buffer(4, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, norm_texels_.handle())
      .image(5, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, nearest_.view(), VK_IMAGE_LAYOUT_GENERAL)
      .update(ctx_, set.value());

  gpu::FrameGraph g;
  auto general = [&](const char* name, const gpu::Image2D& image) {
    return g.import_image(name, image.handle(), image.aspect(), VK_IMAGE_LAYOUT_GENERAL);
  };
  const auto rendered = general("rendered", rendered_);
  const auto vdepth = general("virtual_depth", virtual_depth_);
  const auto rdepth = general("real_depth", real_depth_);
  const auto mixed = general("mixed", mixed_);
  const auto rows = g.import_image("nearest_rows", nearest_rows_.handle(), nearest_rows_.aspect());
  const auto nearest = g.import_image("nearest_real", nearest_.handle(), nearest_.aspect());
  const ReachParams along_rows{{w, h}, {1, 0}, widest_reach}, along_columns{{w, h}, {0, 1}, widest_reach};
  g.add_pass("mix_reach_rows", {{rdepth, Usage::compute_read}, {rows, Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               reach_.dispatch(cmd, rows_set.value(), &along_rows, sizeof along_rows, uint32_t(w),
                               uint32_t(h), 8, 8);
             });
  g.add_pass("mix_reach_columns", {{rows, Usage::compute_read}, {nearest, Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               reach_.dispatch(cmd, columns_set.value(), &along_columns, sizeof along_columns,
                               uint32_t(w), uint32_t(h), 8, 8);
             });
  for (const MixParams& p : params)
    g.add_pass("mix",
               {{rendered, Usage::compute_read},
                {vdepth, Usage::compute_read},
                {rdepth, Usage::compute_read},
                {nearest, Usage::compute_read},
                {mixed, Usage::compute_read_write}},
               [&, p](VkCommandBuffer cmd) {
                 mix_.dispatch(cmd, set.value(), &p, sizeof p, uint32_t(w), uint32_t(h), 8, 8);
               });
  g.mark_output(mixed, Usage::compute_read_write);
  auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
  if (!ms) return ms.error();
  auto images = gpu::download_atlas(ctx_, mixed_, VK_IMAGE_LAYOUT_GENERAL, {n, 1, w, h}, 3);
  if (!images) return images.error();
  MixedStack out;
  out.gpu_ms = ms.value();
  out.stack.images = std::move(images.value());
  out.stack.focus_D = r.focus_D;
  return out;
}

}  // namespace mrfs::render
