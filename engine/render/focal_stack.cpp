#include "engine/render/focal_stack.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numeric>
#include <optional>

#include "engine/core/log.h"
#include "engine/gpu/frame_graph.h"
#include "engine/optics/diopter.h"
#include "shaders/accumulate_comp.h"
#include "shaders/coc_filter_comp.h"
#include "shaders/coc_filter_spans_comp.h"
#include "shaders/mpi_row_prefix_comp.h"
#include "shaders/ddc_comp.h"
#include "shaders/mpi_clear_tiles_comp.h"
#include "shaders/mpi_dilate_comp.h"
#include "shaders/mpi_primary_comp.h"
#include "shaders/mpi_tile_reach_comp.h"
#include "shaders/mpi_warp_comp.h"

namespace mrfs::render {
using core::make_error;
using gpu::Usage;

namespace {
constexpr int tile_px = 16;  // the passes and the occupancy work in 16x16 tiles
// The MPI atlases hold half floats: premultiplied colours and alpha in 0-1 keep 11 bits, more
// than the 8 of the images they come from, at half the memory (eval render: PSNR within 0.01 dB
// of 32-bit atlases).
constexpr VkFormat mpi_format = VK_FORMAT_R16G16B16A16_SFLOAT;
// The focal atlas too, though it sums the planes: a display shows 8 or 10 bits, and a half float
// below 1 is within 1/2048 of the float it rounds. Every pass that writes it stores half the
// bits (lavapipe stores a texel in one loop per 32 bits) and a frame clears half the memory.
constexpr VkFormat focal_format = VK_FORMAT_R16G16B16A16_SFLOAT;
constexpr VkImageUsageFlags atlas_usage =
    VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;

struct MpiParams {  // mpi_primary.comp; mpi_warp.comp adds the shift
  glm::ivec2 size;
  int32_t columns, planes;
  float far_D, step_D;
};
struct WarpParams {
  MpiParams mpi;
  glm::vec2 shift_px_per_D;
};
struct DilateParams {
  glm::ivec2 size, tiles, plane_origin;
  int32_t plane, radius;
};
struct ClearTilesParams {
  glm::ivec2 size, tiles, plane_origin;
  int32_t plane;
};
struct TileReachParams {
  glm::ivec2 tiles;
  int32_t planes;
};
struct RowPrefixParams {
  glm::ivec2 size, tiles, plane_origin;
  int32_t plane;
};
struct FilterParams {
  glm::ivec2 size, tiles, plane_origin;
  int32_t plane, first_blur, blur_count;
  float plane_D, hidden_above_D;
};
struct DdcParams {
  glm::ivec2 size;
  int32_t focal_columns, focal_image;
  float focus_D, coc_px_per_D, near_D, far_D;
  int32_t tap_count;
};
struct AccumulateParams {
  glm::ivec2 size;
  int32_t focal_columns, focal_image;
  float weight;
};
// One disk blur of a plane for one focal image (coc_filter.comp's Blur, std430; three RGBA32F
// texels for coc_filter_spans.comp, which reads only the first two: its fields come first).
struct Blur {
  float ring_weight, inv_area;
  int32_t ring_d2;   // the straddling ring's squared distance (spans filter)
  int32_t whole_d2;  // the last whole ring's squared distance (spans filter)
  glm::ivec2 focal_origin;
  int32_t focal_image, full_end, ring_end;
  int32_t unused[3];
};

constexpr VkBufferUsageFlags storage_and_texels =
    VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT;

struct AtlasShape {
  int columns, rows;
};

// The grid with the fewest unused cells that fits the device (ties: the squarest).
core::Result<AtlasShape> atlas_shape(int images, int width, int height, uint32_t max_dim,
                                     const char* what) {
  std::optional<AtlasShape> best;
  for (int columns = 1; columns <= images; ++columns) {
    const int rows = (images + columns - 1) / columns;
    if (int64_t(columns) * width > max_dim || int64_t(rows) * height > max_dim) continue;
    auto waste = [&](AtlasShape a) { return a.columns * a.rows - images; };
    auto squareness = [&](AtlasShape a) {
      return std::abs(std::log(double(a.columns) * width / (double(a.rows) * height)));
    };
    const AtlasShape candidate{columns, rows};
    if (!best || waste(candidate) < waste(*best) ||
        (waste(candidate) == waste(*best) && squareness(candidate) < squareness(*best)))
      best = candidate;
  }
  if (!best)
    return make_error(std::string(what) + ": " + std::to_string(images) + " images of " +
                      std::to_string(width) + "x" + std::to_string(height) +
                      " px do not fit the device's largest image (" + std::to_string(max_dim) +
                      " px per side); use fewer images or a lower resolution");
  return *best;
}

}  // namespace

bool has_visible_content(scene::Scene& scene) {
  bool found = false;
  scene.registry.view<scene::Mesh, scene::VirtualContent>().each(
      [&](core::Entity, scene::Mesh&, scene::VirtualContent& c) { found = found || c.visible; });
  return found;
}

core::Status check_real_depth(const image::Image& d, int width_px, int height_px) {
  if (d.width != width_px || d.height != height_px || d.channels != 1)
    return make_error("the real depth map is " + std::to_string(d.width) + "x" +
                      std::to_string(d.height) + "x" + std::to_string(d.channels) +
                      ", not one channel of the stack's " + std::to_string(width_px) + "x" +
                      std::to_string(height_px));
  for (size_t i = 0; i < d.pixels.size(); ++i)
    if (!(std::isfinite(d.pixels[i]) && d.pixels[i] >= 0))
      return make_error("the real depth map has " + std::to_string(d.pixels[i]) +
                        " D at pixel (" + std::to_string(i % size_t(d.width)) + ", " +
                        std::to_string(i / size_t(d.width)) +
                        "); depths must be finite and >= 0 D (0 = far)");
  return core::ok_status();
}

double occlusion_tolerance_D(const scene::FocalStackSettings& s) {
  return 0.5 * double(s.mpi_near_D - s.mpi_far_D) / (s.mpi_planes - 1);
}

double mpi_plane_D(const scene::FocalStackSettings& s, int plane) {
  return s.mpi_far_D + plane * double(s.mpi_near_D - s.mpi_far_D) / (s.mpi_planes - 1);
}

double coc_radius_px(const optics::LensModel& lens, double focus_D, double object_D) {
  return 0.5 * optics::coc_diameter_px(lens, focus_D, object_D);
}

float disk_area_px(float radius_px) {
  return std::max(1.0f, 3.14159265f * radius_px * radius_px);
}

std::vector<glm::vec4> disk_taps(double max_radius_px) {
  // Out to 1.5 px beyond the radius: more whole rings than the widest disk's area needs.
  const int reach_sq = int(std::floor(std::pow(max_radius_px + 1.5, 2)));
  const int n = int(std::ceil(max_radius_px + 1.5));
  std::vector<glm::ivec3> offsets;  // dx, dy, squared distance
  for (int dy = -n; dy <= n; ++dy)
    for (int dx = -n; dx <= n; ++dx)
      if (dx * dx + dy * dy <= reach_sq) offsets.emplace_back(dx, dy, dx * dx + dy * dy);
  std::stable_sort(offsets.begin(), offsets.end(),
                   [](const glm::ivec3& a, const glm::ivec3& b) { return a.z < b.z; });
  std::vector<glm::vec4> taps(offsets.size());
  for (size_t i = 0; i < offsets.size();) {
    size_t end = i;
    while (end < offsets.size() && offsets[end].z == offsets[i].z) ++end;
    for (size_t k = i; k < end; ++k)
      taps[k] = {float(offsets[k].x), float(offsets[k].y), std::sqrt(float(offsets[k].z)),
                 float(end)};
    i = end;
  }
  return taps;
}

core::Result<FocalStackSetup> focal_stack_setup(scene::Scene& scene, scene::Eye eye,
                                                std::span<const double> focus_D, int width_px,
                                                int height_px) {
  const core::Entity camera = find_camera(scene, eye);
  if (camera.is_null())
    return make_error(std::string("the scene has no RigCamera for the ") + scene::eye_name(eye) +
                      " eye");
  const auto& rig = scene.registry.get<scene::RigCamera>(camera);
  FocalStackSetup setup;
  setup.width_px = width_px > 0 ? width_px : rig.width_px;
  setup.height_px = height_px > 0 ? height_px : rig.height_px;
  setup.lens = {rig.aperture_mm / 1000.0, rig.fov_y_deg, setup.height_px};
  setup.focus_D.assign(focus_D.begin(), focus_D.end());
  scene.registry.view<scene::FocalStackSettings>().each(
      [&](core::Entity, scene::FocalStackSettings& s) { setup.settings = s; });
  return setup;
}

core::Status validate(const FocalStackSetup& setup) {
  const auto& s = setup.settings;
  if (setup.width_px < 1 || setup.height_px < 1)
    return make_error("focal stack resolution must be at least 1x1, got " +
                      std::to_string(setup.width_px) + "x" + std::to_string(setup.height_px));
  if (setup.width_px > 65535)  // the spans filter's row ranges pack two 16-bit columns
    return make_error("focal stack width must be at most 65535 px, got " +
                      std::to_string(setup.width_px));
  if (!(setup.lens.aperture_m > 0) || !std::isfinite(setup.lens.aperture_m))
    return make_error("RigCamera.aperture_mm must be positive for a focal stack, got " +
                      std::to_string(setup.lens.aperture_m * 1000.0));
  if (s.mpi_planes < 2)
    return make_error("FocalStackSettings.mpi_planes must be at least 2, got " +
                      std::to_string(s.mpi_planes));
  if (!(s.mpi_far_D >= 0) || !(s.mpi_near_D > s.mpi_far_D))
    return make_error("FocalStackSettings needs 0 <= mpi_far_D < mpi_near_D, got " +
                      std::to_string(s.mpi_far_D) + " and " + std::to_string(s.mpi_near_D));
  if (s.dilation_iterations < 0 || s.dilation_size < 1 || s.dilation_size % 2 == 0)
    return make_error("FocalStackSettings.dilation_size must be odd and positive, got " +
                      std::to_string(s.dilation_size));
  if (s.accum_grid < 1)
    return make_error("FocalStackSettings.accum_grid must be at least 1, got " +
                      std::to_string(s.accum_grid));
  if (setup.focus_D.empty()) return make_error("a focal stack needs at least one focus distance");
  if (!setup.real_depth_D.empty()) {
    if (auto st = check_real_depth(setup.real_depth_D, setup.width_px, setup.height_px); !st)
      return st;
    if (s.method != scene::FocalStackMethod::five && s.method != scene::FocalStackMethod::stereo)
      return make_error(
          "occlusion by the real depth needs an MPI method (FocalStackSettings.method five or "
          "stereo)");
  }
  for (size_t i = 0; i < setup.focus_D.size(); ++i) {
    const double d = setup.focus_D[i];
    if (!(d >= s.mpi_far_D - 1e-6 && d <= s.mpi_near_D + 1e-6))
      return make_error("focus distance " + std::to_string(i) + " (" + std::to_string(d) +
                        " D) is outside the MPI range " + std::to_string(s.mpi_far_D) + "-" +
                        std::to_string(s.mpi_near_D) + " D");
  }
  return core::ok_status();
}

struct FocalStackRenderer::Frame {
  FocalStackSetup setup;
  AtlasShape mpi_shape{}, focal_shape{};
  glm::ivec2 size{0}, tiles{0};
  gpu::Image2D mpi[2], primary_plane, focal;
  // RGBA32F atlas like focal, for the ground truth (accumulation of views); made on demand.
  gpu::Image2D accumulation;
  gpu::Image2D focal_depth;  // R32F atlas like focal: alpha-weighted diopters
  gpu::Image2D real_depth;   // RG32F, r: diopters of the real surface (zero: nothing real)
  bool real_depth_is_zero = false;  // real_depth holds zeros (nothing real) from an earlier call
  bool filtered = false;     // this call ran the MPI filter (which writes focal_depth if kept)
  gpu::Buffer occupancy, taps, blurs;
  // Per plane, the tiles its content reaches: indirect dispatch counts and tile indices.
  gpu::Buffer tile_args, tile_list;
  // The blur table, occupancy and tile lists as storage texel buffers for the passes that read
  // or mark them: lavapipe loads or stores a storage-buffer element lane by lane, with a bounds
  // test and a branch per lane, and fetches from a uniform texel buffer in a function call that
  // spills every live register; a storage texel is one inline gather, or a cheaper store loop.
  gpu::BufferView blur_texels, occupancy_texels, tile_texels;
  gpu::Buffer dilate_reach, filter_reach;  // per plane, in tiles (mpi_tile_reach.comp)
  // The tiles with colour after the last filter pass (reach 0 of its final occupancy): the next
  // frame empties only these. Every pass that writes the MPI marks the tiles it writes colour
  // into, and writes nothing else but zeros, so both atlases are empty outside them.
  gpu::Buffer clear_reach, clear_args, clear_list;
  gpu::BufferView clear_texels;
  // Per tile of each plane, 1 where a dilation iteration filled a pixel (changed[i % 2] for
  // iteration i); the next iteration runs over the tiles within change_reach (1) of those.
  gpu::Buffer changed[2], change_reach;
  gpu::BufferView changed_texels[2];
  VkDescriptorSet dilate_reach_set{}, filter_reach_set{}, clear_reach_set{}, clear_tiles_set{};
  VkDescriptorSet change_reach_sets[2]{};
  // True when the clear lists are the last filter pass's, which cover every MPI tile written
  // since the atlases were last empty (false after a failure, or for new atlases).
  bool lists_cover_written_tiles = false;
  int tap_count = 0;
  int result = 0;                // which mpi[] holds the MPI after dilation
  std::vector<Blur> blur_table;  // per plane, the focal images by ascending radius
  VkDescriptorSet dilate_sets[2]{}, filter_sets[2]{};
  // The spans filter's row prefix sums of one plane (reused plane after plane), the distance
  // along the row to the plane's nearest colour and, per row, the pixel range they cover.
  gpu::Image2D row_prefix, row_distance;
  gpu::Image2D row_ranges;
  VkDescriptorSet row_prefix_sets[2]{}, spans_set{};
  std::map<std::pair<const gpu::ComputePipeline*, VkImageView>, VkDescriptorSet> view_sets;

  int planes() const { return setup.settings.mpi_planes; }
  glm::ivec2 mpi_origin(int plane) const {
    return glm::ivec2(plane % mpi_shape.columns, plane / mpi_shape.columns) * size;
  }
  glm::ivec2 focal_origin(int image) const {
    return glm::ivec2(image % focal_shape.columns, image / focal_shape.columns) * size;
  }
  int focal_images() const { return int(setup.focus_D.size()); }
  MpiParams mpi_params() const {
    const auto& s = setup.settings;
    return {size, mpi_shape.columns, s.mpi_planes, s.mpi_far_D,
            (s.mpi_near_D - s.mpi_far_D) / float(s.mpi_planes - 1)};
  }
};

core::Result<std::unique_ptr<FocalStackRenderer>> FocalStackRenderer::create(gpu::Context& ctx,
                                                                             Renderer& renderer) {
  std::unique_ptr<FocalStackRenderer> r(new FocalStackRenderer(ctx, renderer));
  if (auto s = r->init(); !s) return s.error();
  return r;
}

FocalStackRenderer::FocalStackRenderer(gpu::Context& ctx, Renderer& renderer)
    : ctx_(ctx), renderer_(renderer) {}

FocalStackRenderer::~FocalStackRenderer() {
  vkDeviceWaitIdle(ctx_.device());
}

core::Status FocalStackRenderer::init() {
  const auto img = gpu::storage_image();
  const auto buf = gpu::storage_buffer();
  const auto texels = gpu::storage_texel_buffer();
  const gpu::DescriptorBinding mpi_generation[5] = {img, img, img, img, texels};
  const gpu::DescriptorBinding dilate[6] = {img, img, img, texels, texels, texels};
  const gpu::DescriptorBinding filter[7] = {img, img, buf, buf, texels, img, img};
  const gpu::DescriptorBinding row_prefix[5] = {img, img, texels, img, img};
  const gpu::DescriptorBinding spans_filter[8] = {img, texels, texels, img, img, img, img, img};
  const gpu::DescriptorBinding ddc[4] = {img, img, img, buf};
  const gpu::DescriptorBinding accumulate[2] = {img, img};
  const gpu::DescriptorBinding tile_reach[4] = {texels, buf, buf, buf};
  const gpu::DescriptorBinding clear_tiles[3] = {img, img, texels};
  const int32_t without_depth[1] = {0};  // the filters' write_depth
  const gpu::ComputePipelineSpec specs[] = {
      {&primary_, shaders::mpi_primary_comp, mpi_generation, sizeof(MpiParams)},
      {&warp_, shaders::mpi_warp_comp, mpi_generation, sizeof(WarpParams)},
      {&dilate_, shaders::mpi_dilate_comp, dilate, sizeof(DilateParams)},
      {&filter_, shaders::coc_filter_comp, filter, sizeof(FilterParams)},
      {&row_prefix_, shaders::mpi_row_prefix_comp, row_prefix, sizeof(RowPrefixParams)},
      {&spans_filter_, shaders::coc_filter_spans_comp, spans_filter, sizeof(FilterParams)},
      {&filter_without_depth_, shaders::coc_filter_comp, filter, sizeof(FilterParams),
       without_depth},
      {&spans_filter_without_depth_, shaders::coc_filter_spans_comp, spans_filter,
       sizeof(FilterParams), without_depth},
      {&ddc_, shaders::ddc_comp, ddc, sizeof(DdcParams)},
      {&accumulate_, shaders::accumulate_comp, accumulate, sizeof(AccumulateParams)},
      {&tile_reach_, shaders::mpi_tile_reach_comp, tile_reach, sizeof(TileReachParams)},
      {&clear_tiles_, shaders::mpi_clear_tiles_comp, clear_tiles, sizeof(ClearTilesParams)},
  };
  if (auto s = gpu::create_compute_pipelines(ctx_, specs, 64); !s) return s;
  auto ts = gpu::TimestampQueries::create(ctx_, 2);
  if (!ts) return ts.error();
  timestamps_ = std::move(ts.value());
  return core::ok_status();
}

core::Result<FocalStackRenderer::Frame*> FocalStackRenderer::frame_for(
    const FocalStackSetup& setup) {
  const auto& s = setup.settings;
  const bool same_shape = frame_ && frame_->size == glm::ivec2(setup.width_px, setup.height_px) &&
                          frame_->planes() == s.mpi_planes &&
                          frame_->focal_images() == int(setup.focus_D.size());
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx_.physical_device(), &props);
  if (!same_shape) {
    frame_.reset();
    for (auto* p : {&primary_, &warp_, &dilate_, &filter_, &row_prefix_,
                    &spans_filter_, &ddc_, &accumulate_, &tile_reach_, &clear_tiles_})
      p->descriptors().reset();
    const uint32_t max_dim = props.limits.maxImageDimension2D;
    auto mpi_shape =
        atlas_shape(s.mpi_planes, setup.width_px, setup.height_px, max_dim, "MPI planes");
    if (!mpi_shape) return mpi_shape.error();
    auto focal_shape = atlas_shape(int(setup.focus_D.size()), setup.width_px, setup.height_px,
                                   max_dim, "focal images");
    if (!focal_shape) return focal_shape.error();
    // Two MPI atlases (dilation ping-pongs), the focal atlas and its depth, one plane's row
    // prefix sums (16 bytes a pixel) and row distances, the primary plane map and the real
    // depth (8 each; not the ground truth's accumulation atlas, which only `eval render` makes).
    const double pixels = double(setup.width_px) * setup.height_px;
    const double focal_cells = focal_shape.value().columns * focal_shape.value().rows;
    const double mpi_cells = mpi_shape.value().columns * mpi_shape.value().rows;
    const double bytes = pixels * (8.0 * 2.0 * mpi_cells + 8.0 * focal_cells + 16.0 + 2 * 8.0 +
                                   4.0 * (focal_cells + 1.0));
    VkPhysicalDeviceMemoryProperties memory;
    vkGetPhysicalDeviceMemoryProperties(ctx_.physical_device(), &memory);
    double heap = 0;
    for (uint32_t i = 0; i < memory.memoryHeapCount; ++i)
      if (memory.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
        heap = std::max(heap, double(memory.memoryHeaps[i].size));
    if (bytes > 0.8 * heap)
      return make_error(
          "a focal stack of " + std::to_string(setup.focus_D.size()) + " images with " +
          std::to_string(s.mpi_planes) + " MPI planes at " + std::to_string(setup.width_px) + "x" +
          std::to_string(setup.height_px) + " needs " + std::to_string(int64_t(bytes / 1048576)) +
          " MiB of GPU memory; the device has " + std::to_string(int64_t(heap / 1048576)) + " MiB");

    auto f = std::make_unique<Frame>();
    f->mpi_shape = mpi_shape.value();
    f->focal_shape = focal_shape.value();
    f->size = {setup.width_px, setup.height_px};
    f->tiles = (f->size + tile_px - 1) / tile_px;
    const auto w = uint32_t(setup.width_px), h = uint32_t(setup.height_px);
    for (auto& m : f->mpi) {
      auto a = gpu::Image2D::create(ctx_, w * f->mpi_shape.columns, h * f->mpi_shape.rows,
                                    mpi_format, atlas_usage);
      if (!a) return a.error();
      m = std::move(a.value());
    }
    // The primary surface's plane per pixel, in r alone: an RG32F texel rather than an R32F one
    // because llvmpipe loads a 32-bit texel with a vector gather (slow on AMD CPUs: a third of
    // the warp's time where it reads the plane at the warped pixel) and a 64-bit one lane by lane.
    auto plane = gpu::Image2D::create(ctx_, w, h, VK_FORMAT_R32G32_SFLOAT,
                                      VK_IMAGE_USAGE_STORAGE_BIT);
    auto focal = gpu::Image2D::create(ctx_, w * f->focal_shape.columns, h * f->focal_shape.rows,
                                      focal_format, atlas_usage);
    auto focal_depth =
        gpu::Image2D::create(ctx_, w * f->focal_shape.columns, h * f->focal_shape.rows,
                             VK_FORMAT_R32_SFLOAT, atlas_usage);
    // In r alone, as RG32F for the primary plane's reason (above): the filters read it at
    // every pixel of every plane.
    auto real_depth = gpu::Image2D::create(
        ctx_, w, h, VK_FORMAT_R32G32_SFLOAT,
        VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT);
    // One pixel wider than a plane: a row's prefix sums run to one past its last pixel.
    auto row_prefix = gpu::Image2D::create(ctx_, w + 1, h, VK_FORMAT_R32G32B32A32_SFLOAT,
                                           VK_IMAGE_USAGE_STORAGE_BIT);
    auto row_distance =
        gpu::Image2D::create(ctx_, w, h, VK_FORMAT_R32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT);
    // Per row the range its prefix sums cover (first, last + 1, 16 bits each): one texel per
    // row, read inline (lavapipe fetches from a uniform texel buffer in a function call, and
    // spills every live register around it).
    auto row_ranges = gpu::Image2D::create(ctx_, h, 1, VK_FORMAT_R32_UINT,
                                           VK_IMAGE_USAGE_STORAGE_BIT);
    if (!focal_depth) return focal_depth.error();
    if (!real_depth) return real_depth.error();
    if (!row_prefix) return row_prefix.error();
    if (!row_distance) return row_distance.error();
    if (!row_ranges) return row_ranges.error();
    f->row_prefix = std::move(row_prefix.value());
    f->row_distance = std::move(row_distance.value());
    f->row_ranges = std::move(row_ranges.value());
    f->focal_depth = std::move(focal_depth.value());
    f->real_depth = std::move(real_depth.value());
    const size_t plane_tiles = size_t(f->tiles.x) * f->tiles.y * s.mpi_planes;
    // The occupancy and tile lists are read as texel buffers: one texel per tile of each plane.
    if (plane_tiles > props.limits.maxTexelBufferElements)
      return make_error("focal stack: " + std::to_string(s.mpi_planes) + " MPI planes of " +
                        std::to_string(w) + "x" + std::to_string(h) + " px have " +
                        std::to_string(plane_tiles) + " tiles, more than the device's " +
                        "texel-buffer size (" +
                        std::to_string(props.limits.maxTexelBufferElements) + ")");
    auto occ = gpu::Buffer::create(ctx_, sizeof(uint32_t) * plane_tiles, storage_and_texels);
    auto tile_args = gpu::Buffer::create(
        ctx_, 4 * sizeof(uint32_t) * size_t(s.mpi_planes),  // x, y, z, pad
        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT |
            VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    auto tile_list = gpu::Buffer::create(ctx_, sizeof(uint32_t) * plane_tiles, storage_and_texels);
    auto dilate_reach = gpu::Buffer::create(ctx_, sizeof(int32_t) * size_t(s.mpi_planes),
                                            VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    auto filter_reach = gpu::Buffer::create(ctx_, sizeof(int32_t) * size_t(s.mpi_planes),
                                            VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    auto clear_reach = gpu::Buffer::create(ctx_, sizeof(int32_t) * size_t(s.mpi_planes),
                                           VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    auto clear_args = gpu::Buffer::create(
        ctx_, 4 * sizeof(uint32_t) * size_t(s.mpi_planes),
        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT |
            VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    auto clear_list =
        gpu::Buffer::create(ctx_, sizeof(uint32_t) * plane_tiles, storage_and_texels);
    constexpr VkBufferUsageFlags marks = storage_and_texels | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    auto changed_a = gpu::Buffer::create(ctx_, sizeof(uint32_t) * plane_tiles, marks);
    auto changed_b = gpu::Buffer::create(ctx_, sizeof(uint32_t) * plane_tiles, marks);
    auto change_reach = gpu::Buffer::create(ctx_, sizeof(int32_t) * size_t(s.mpi_planes),
                                            VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    if (!plane) return plane.error();
    if (!focal) return focal.error();
    for (auto* b : {&occ, &tile_args, &tile_list, &dilate_reach, &filter_reach, &clear_reach,
                    &clear_args, &clear_list, &changed_a, &changed_b, &change_reach})
      if (!*b) return b->error();
    f->primary_plane = std::move(plane.value());
    f->focal = std::move(focal.value());
    f->occupancy = std::move(occ.value());
    auto occupancy_texels = gpu::BufferView::create(ctx_, f->occupancy, VK_FORMAT_R32_UINT);
    if (!occupancy_texels) return occupancy_texels.error();
    f->occupancy_texels = std::move(occupancy_texels.value());
    f->tile_args = std::move(tile_args.value());
    f->tile_list = std::move(tile_list.value());
    auto tile_texels = gpu::BufferView::create(ctx_, f->tile_list, VK_FORMAT_R32_UINT);
    if (!tile_texels) return tile_texels.error();
    f->tile_texels = std::move(tile_texels.value());
    f->dilate_reach = std::move(dilate_reach.value());
    f->filter_reach = std::move(filter_reach.value());
    f->clear_reach = std::move(clear_reach.value());
    std::memset(f->clear_reach.mapped(), 0, f->clear_reach.size());  // the tiles with colour
    f->clear_args = std::move(clear_args.value());
    f->clear_list = std::move(clear_list.value());
    auto clear_texels = gpu::BufferView::create(ctx_, f->clear_list, VK_FORMAT_R32_UINT);
    if (!clear_texels) return clear_texels.error();
    f->clear_texels = std::move(clear_texels.value());
    f->changed[0] = std::move(changed_a.value());
    f->changed[1] = std::move(changed_b.value());
    for (int i = 0; i < 2; ++i) {
      auto view = gpu::BufferView::create(ctx_, f->changed[i], VK_FORMAT_R32_UINT);
      if (!view) return view.error();
      f->changed_texels[i] = std::move(view.value());
    }
    f->change_reach = std::move(change_reach.value());
    const std::vector<int32_t> one_tile(size_t(s.mpi_planes), 1);  // the window < a tile
    f->change_reach.write(one_tile.data(), one_tile.size() * sizeof(int32_t));
    auto clear_set = clear_tiles_.descriptors().allocate();
    if (!clear_set) return clear_set.error();
    f->clear_tiles_set = clear_set.value();
    gpu::DescriptorWriter()
        .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->mpi[0].view(), VK_IMAGE_LAYOUT_GENERAL)
        .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->mpi[1].view(), VK_IMAGE_LAYOUT_GENERAL)
        .texel_buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f->clear_texels.handle())
        .update(ctx_, f->clear_tiles_set);
    struct ReachLists {
      VkDescriptorSet* set;
      const gpu::BufferView* marks;
      const gpu::Buffer *reach, *args, *list;
    };
    const gpu::BufferView* occupancy = &f->occupancy_texels;
    for (const ReachLists& r :
         {ReachLists{&f->dilate_reach_set, occupancy, &f->dilate_reach, &f->tile_args,
                     &f->tile_list},
          ReachLists{&f->filter_reach_set, occupancy, &f->filter_reach, &f->tile_args,
                     &f->tile_list},
          ReachLists{&f->clear_reach_set, occupancy, &f->clear_reach, &f->clear_args,
                     &f->clear_list},
          ReachLists{&f->change_reach_sets[0], &f->changed_texels[0], &f->change_reach,
                     &f->tile_args, &f->tile_list},
          ReachLists{&f->change_reach_sets[1], &f->changed_texels[1], &f->change_reach,
                     &f->tile_args, &f->tile_list}}) {
      auto allocated = tile_reach_.descriptors().allocate();
      if (!allocated) return allocated.error();
      *r.set = allocated.value();
      gpu::DescriptorWriter()
          .texel_buffer(0, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, r.marks->handle())
          .buffer(1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, r.reach->handle())
          .buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, r.args->handle())
          .buffer(3, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, r.list->handle())
          .update(ctx_, *r.set);
    }
    // The spans filter reads the MPI only through its row prefix sums: one set for both.
    auto sp = spans_filter_.descriptors().allocate();
    if (!sp) return sp.error();
    f->spans_set = sp.value();
    for (int i = 0; i < 2; ++i) {
      auto d = dilate_.descriptors().allocate();
      auto k = filter_.descriptors().allocate();
      auto rp = row_prefix_.descriptors().allocate();
      if (!d || !k || !rp) return make_error("out of focal-stack descriptor sets");
      f->dilate_sets[i] = d.value();
      f->filter_sets[i] = k.value();
      f->row_prefix_sets[i] = rp.value();
      gpu::DescriptorWriter()
          .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->mpi[i].view(), VK_IMAGE_LAYOUT_GENERAL)
          .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->row_prefix.view(), VK_IMAGE_LAYOUT_GENERAL)
          .texel_buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f->occupancy_texels.handle())
          .image(3, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->row_ranges.view(), VK_IMAGE_LAYOUT_GENERAL)
          .image(4, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->row_distance.view(),
                 VK_IMAGE_LAYOUT_GENERAL)
          .update(ctx_, f->row_prefix_sets[i]);
      gpu::DescriptorWriter()
          .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->mpi[i].view(), VK_IMAGE_LAYOUT_GENERAL)
          .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->mpi[1 - i].view(), VK_IMAGE_LAYOUT_GENERAL)
          .image(2, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f->primary_plane.view(),
                 VK_IMAGE_LAYOUT_GENERAL)
          .texel_buffer(3, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f->tile_texels.handle())
          .texel_buffer(4, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f->occupancy_texels.handle())
          .texel_buffer(5, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f->changed_texels[i].handle())
          .update(ctx_, f->dilate_sets[i]);
    }
    frame_ = std::move(f);
  }
  Frame& f = *frame_;
  f.setup = setup;
  f.filtered = false;
  // The real depth the filter tests against: zero (far, hides nothing) when none is given,
  // uploaded once for as long as no call gives one.
  if (!setup.real_depth_D.empty() || !f.real_depth_is_zero) {
    const bool zero = setup.real_depth_D.empty();
    const image::Image zeros = zero ? image::Image(setup.width_px, setup.height_px, 1)
                                    : image::Image();
    // One channel into the RG32F image's r, converted as it is copied (no two-channel host copy).
    const image::Image& depth = zero ? zeros : setup.real_depth_D;
    if (auto st = gpu::upload_atlas(ctx_, f.real_depth, {&depth, 1}, 1, VK_IMAGE_LAYOUT_GENERAL);
        !st)
      return st.error();
    f.real_depth_is_zero = zero;
  }

  // The blur table and taps depend on the lens and focus distances: rebuilt every call.
  // CoC radius per plane and focal image, and the widest per plane.
  const int n = f.focal_images();
  std::vector<float> radius(size_t(s.mpi_planes) * n), widest(size_t(s.mpi_planes), 0.0f);
  for (int p = 0; p < s.mpi_planes; ++p)
    for (int i = 0; i < n; ++i) {
      const float r = float(coc_radius_px(setup.lens, setup.focus_D[size_t(i)], mpi_plane_D(s, p)));
      radius[size_t(p * n + i)] = r;
      widest[size_t(p)] = std::max(widest[size_t(p)], r);
    }
  // The tap list grows with the widest radius squared: 2048 px is 13 M taps (210 MB).
  const double widest_px = *std::max_element(widest.begin(), widest.end());
  if (widest_px > 2048.0)
    return make_error("focal stack: a circle of confusion of " + std::to_string(widest_px) +
                      " px radius is wider than the filters support (2048 px)");
  const std::vector<glm::vec4> taps = disk_taps(widest_px);
  f.tap_count = int(taps.size());
  f.blur_table.clear();
  auto squared_distance = [&](int tap) {
    const float d = taps[size_t(tap)].z;
    return int(std::lround(d * d));
  };
  for (int p = 0; p < s.mpi_planes; ++p) {
    std::vector<int> by_radius(static_cast<size_t>(n));
    std::iota(by_radius.begin(), by_radius.end(), 0);
    std::stable_sort(by_radius.begin(), by_radius.end(), [&](int a, int b) {
      return radius[size_t(p * n + a)] < radius[size_t(p * n + b)];
    });
    for (const int i : by_radius) {
      Blur b{};
      b.focal_image = i;
      b.focal_origin = f.focal_origin(i);
      const float area = disk_area_px(radius[size_t(p * n + i)]);
      b.inv_area = 1.0f / area;
      // Whole rings while they fit in the area, then the straddling ring's fraction.
      int next = 0;
      while (next < int(taps.size()) && taps[size_t(next)].w <= area)
        next = int(taps[size_t(next)].w);
      b.full_end = b.ring_end = next;
      if (next < int(taps.size())) {
        b.ring_end = int(taps[size_t(next)].w);
        b.ring_weight = (area - float(next)) / float(b.ring_end - next);
      }
      b.whole_d2 = squared_distance(b.full_end - 1);
      // A ring of weight 0 (a disk of area 1) adds nothing: the disk ends at the whole rings.
      b.ring_d2 = b.ring_weight > 0.0f ? squared_distance(b.ring_end - 1) : b.whole_d2;
      f.blur_table.push_back(b);
    }
  }
  auto tap_buffer = gpu::Buffer::create(ctx_, taps.size() * sizeof(glm::vec4),
                                        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  auto blur_buffer =
      gpu::Buffer::create(ctx_, f.blur_table.size() * sizeof(Blur), storage_and_texels);
  if (!tap_buffer) return tap_buffer.error();
  if (!blur_buffer) return blur_buffer.error();
  f.taps = std::move(tap_buffer.value());
  f.blurs = std::move(blur_buffer.value());
  // A Blur is three RGBA32F texels (its ints read back with floatBitsToInt).
  static_assert(sizeof(Blur) == 3 * sizeof(glm::vec4));
  if (3 * f.blur_table.size() > props.limits.maxTexelBufferElements)
    return make_error("focal stack: " + std::to_string(s.mpi_planes) + " MPI planes x " +
                      std::to_string(n) + " focal images exceed the device's texel-buffer size");
  auto blur_texels = gpu::BufferView::create(ctx_, f.blurs, VK_FORMAT_R32G32B32A32_SFLOAT);
  if (!blur_texels) return blur_texels.error();
  f.blur_texels = std::move(blur_texels.value());
  f.taps.write(taps.data(), taps.size() * sizeof(glm::vec4));
  f.blurs.write(f.blur_table.data(), f.blur_table.size() * sizeof(Blur));
  // The sorted/naive filter's sets, and the spans filter's (the blur table as texels, the row
  // prefix sums, their ranges and the distances to colour).
  for (int i = 0; i < 2; ++i) {
    gpu::DescriptorWriter()
        .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.mpi[i].view(), VK_IMAGE_LAYOUT_GENERAL)
        .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.focal.view(), VK_IMAGE_LAYOUT_GENERAL)
        .buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, f.taps.handle())
        .buffer(3, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, f.blurs.handle())
        .texel_buffer(4, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f.tile_texels.handle())
        .image(5, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.real_depth.view(), VK_IMAGE_LAYOUT_GENERAL)
        .image(6, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.focal_depth.view(), VK_IMAGE_LAYOUT_GENERAL)
        .update(ctx_, f.filter_sets[i]);
  }
  gpu::DescriptorWriter()
      .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.focal.view(), VK_IMAGE_LAYOUT_GENERAL)
      .texel_buffer(1, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f.blur_texels.handle())
      .texel_buffer(2, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f.tile_texels.handle())
      .image(3, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.real_depth.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(4, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.focal_depth.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(5, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.row_prefix.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(6, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.row_ranges.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(7, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.row_distance.view(), VK_IMAGE_LAYOUT_GENERAL)
      .update(ctx_, f.spans_set);
  // How far content spreads, in tiles: dilation over all its iterations; the filter by the
  // widest blur of each plane.
  std::vector<int32_t> dilate_reach(
      size_t(s.mpi_planes), (s.dilation_size / 2 * s.dilation_iterations + tile_px - 1) / tile_px);
  std::vector<int32_t> filter_reach;
  for (float r : widest) filter_reach.push_back(int32_t(std::ceil((r + 1.5f) / tile_px)));
  f.dilate_reach.write(dilate_reach.data(), dilate_reach.size() * sizeof(int32_t));
  f.filter_reach.write(filter_reach.data(), filter_reach.size() * sizeof(int32_t));
  // DDC sets point at the taps buffer just replaced.
  f.view_sets.clear();
  ddc_.descriptors().reset();
  primary_.descriptors().reset();
  warp_.descriptors().reset();
  accumulate_.descriptors().reset();
  return &f;
}

// Descriptor sets for passes that read a view: (view colour, view depth, target...) per
// pipeline, cached per view images for the frame.
VkDescriptorSet FocalStackRenderer::view_set(gpu::ComputePipeline& pipeline, ViewImages view,
                                             Frame& f) {
  const auto key = std::make_pair(&pipeline, view.color->view());
  auto it = f.view_sets.find(key);
  if (it != f.view_sets.end()) return it->second;
  auto set = pipeline.descriptors().allocate();
  MRFS_ASSERT(set, "focal-stack view descriptor sets exhausted");
  gpu::DescriptorWriter w;
  w.image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, view.color->view(), VK_IMAGE_LAYOUT_GENERAL);
  if (&pipeline == &accumulate_) {
    w.image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.accumulation.view(), VK_IMAGE_LAYOUT_GENERAL);
  } else {
    w.image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, view.depth->view(), VK_IMAGE_LAYOUT_GENERAL);
    if (&pipeline == &ddc_) {
      w.image(2, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.focal.view(), VK_IMAGE_LAYOUT_GENERAL);
      w.buffer(3, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, f.taps.handle());
    } else {  // mpi_primary / mpi_warp
      w.image(2, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.mpi[0].view(), VK_IMAGE_LAYOUT_GENERAL);
      w.image(3, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, f.primary_plane.view(), VK_IMAGE_LAYOUT_GENERAL);
      w.texel_buffer(4, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, f.occupancy_texels.handle());
    }
  }
  w.update(ctx_, set.value());
  return f.view_sets[key] = set.value();
}

namespace {
// An image that passes have left in VK_IMAGE_LAYOUT_GENERAL.
gpu::ResourceId import_general(gpu::FrameGraph& g, const char* name, const gpu::Image2D& image) {
  return g.import_image(name, image.handle(), image.aspect(), VK_IMAGE_LAYOUT_GENERAL);
}

void clear_image(VkCommandBuffer cmd, const gpu::Image2D& image) {
  const VkClearColorValue zero{{0.0f, 0.0f, 0.0f, 0.0f}};
  const VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  vkCmdClearColorImage(cmd, image.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &zero, 1, &range);
}
}  // namespace

core::Status FocalStackRenderer::begin_mpi(Frame& f, ViewImages primary, FocalStackTimings& t) {
  gpu::FrameGraph g;
  const auto color = import_general(g, "view_color", *primary.color);
  const auto depth = import_general(g, "view_depth", *primary.depth);
  // Both atlases start empty (dilation leaves the tiles content cannot reach alone): new ones
  // are cleared whole, afterwards only the tiles the last frame's passes wrote.
  const bool by_tiles = f.lists_cover_written_tiles;
  f.lists_cover_written_tiles = false;
  const VkImageLayout kept = by_tiles ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_UNDEFINED;
  const auto mpi = g.import_image("mpi", f.mpi[0].handle(), f.mpi[0].aspect(), kept);
  const auto scratch = g.import_image("mpi_scratch", f.mpi[1].handle(), f.mpi[1].aspect(), kept);
  const auto focal = g.import_image("focal", f.focal.handle(), f.focal.aspect());
  const auto plane =
      g.import_image("primary_plane", f.primary_plane.handle(), f.primary_plane.aspect());
  const auto focal_depth =
      g.import_image("focal_depth", f.focal_depth.handle(), f.focal_depth.aspect());
  // No tile has colour yet: the passes that write the MPI mark the ones they fill.
  std::memset(f.occupancy.mapped(), 0, f.occupancy.size());
  const auto occupancy = g.import_buffer("occupancy", f.occupancy.handle());
  g.add_pass("clear_focal", {{focal, Usage::transfer_dst}, {focal_depth, Usage::transfer_dst}},
             [&](VkCommandBuffer cmd) {
               clear_image(cmd, f.focal);
               if (f.setup.keep_depth) clear_image(cmd, f.focal_depth);
             });
  if (by_tiles) {
    const auto args = g.import_buffer("clear_args", f.clear_args.handle());
    const auto list = g.import_buffer("clear_list", f.clear_list.handle());
    g.add_pass("clear_tiles",
               {{args, Usage::indirect_read},
                {list, Usage::compute_read},
                {mpi, Usage::compute_write},
                {scratch, Usage::compute_write}},
               [&](VkCommandBuffer cmd) {
                 for (int p = 0; p < f.planes(); ++p) {
                   const ClearTilesParams c{f.size, f.tiles, f.mpi_origin(p), p};
                   clear_tiles_.dispatch_indirect(cmd, f.clear_tiles_set, &c, sizeof c,
                                                  f.clear_args.handle(),
                                                  VkDeviceSize(p) * 4 * sizeof(uint32_t));
                 }
               });
  } else {
    g.add_pass("clear_mpi", {{mpi, Usage::transfer_dst}, {scratch, Usage::transfer_dst}},
               [&](VkCommandBuffer cmd) {
                 clear_image(cmd, f.mpi[0]);
                 clear_image(cmd, f.mpi[1]);
               });
  }
  const MpiParams params = f.mpi_params();
  const VkDescriptorSet set = view_set(primary_, primary, f);
  g.add_pass("mpi_primary",
             {{color, Usage::compute_read},
              {depth, Usage::compute_read},
              {mpi, Usage::compute_write},
              {plane, Usage::compute_write},
              {occupancy, Usage::compute_read_write}},
             [&](VkCommandBuffer cmd) {
               primary_.dispatch(cmd, set, &params, sizeof params, uint32_t(f.size.x),
                                 uint32_t(f.size.y), 8, 8);
             });
  for (auto r : {mpi, scratch, plane, focal, focal_depth})
    g.mark_output(r, Usage::compute_read_write);
  g.mark_output(occupancy, Usage::compute_read_write);
  auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
  if (!ms) return ms.error();
  t.mpi_ms += ms.value();
  return core::ok_status();
}

core::Status FocalStackRenderer::warp_into_mpi(Frame& f, ViewImages secondary, glm::vec2 offset_m,
                                               FocalStackTimings& t) {
  gpu::FrameGraph g;
  const auto color = import_general(g, "view_color", *secondary.color);
  const auto depth = import_general(g, "view_depth", *secondary.depth);
  const auto mpi = import_general(g, "mpi", f.mpi[0]);
  const auto plane = import_general(g, "primary_plane", f.primary_plane);
  const auto occupancy = g.import_buffer("occupancy", f.occupancy.handle());
  // A point at D diopters seen by the primary at p is at p + (-f u, f v) * D in a view
  // displaced by (u, v) (image y points down).
  const float focal_px = float(f.setup.lens.focal_length_px());
  const WarpParams params{f.mpi_params(), {-focal_px * offset_m.x, focal_px * offset_m.y}};
  const VkDescriptorSet set = view_set(warp_, secondary, f);
  g.add_pass("mpi_warp",
             {{color, Usage::compute_read},
              {depth, Usage::compute_read},
              {plane, Usage::compute_read},
              {mpi, Usage::compute_read_write},
              {occupancy, Usage::compute_read_write}},
             [&](VkCommandBuffer cmd) {
               warp_.dispatch(cmd, set, &params, sizeof params, uint32_t(f.size.x),
                              uint32_t(f.size.y), 8, 8);
             });
  g.mark_output(mpi, Usage::compute_read_write);
  g.mark_output(occupancy, Usage::compute_read_write);
  auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
  if (!ms) return ms.error();
  t.mpi_ms += ms.value();
  return core::ok_status();
}

core::Status FocalStackRenderer::dilate_and_filter(Frame& f, FocalStackTimings& t) {
  const auto& s = f.setup.settings;
  const TileReachParams reach{f.tiles, s.mpi_planes};
  const uint32_t plane_tiles = uint32_t(f.tiles.x * f.tiles.y * s.mpi_planes);
  // The lists of the tiles within each plane's reach (reach_set: dilation, filter, clear or a
  // dilation iteration's changes) of the tiles `marks` holds (the occupancy that the passes
  // writing the MPI marked, or the tiles a dilation iteration changed). The tile counts are
  // reset in the graph, so that a graph can build one list after another into the same buffers.
  std::vector<uint32_t> no_tiles(size_t(s.mpi_planes) * 4, 0);  // per plane x = 0, y = z = 1
  for (size_t p = 0; p < no_tiles.size(); p += 4) no_tiles[p + 1] = no_tiles[p + 2] = 1;
  auto add_tile_lists = [&](gpu::FrameGraph& g, gpu::ResourceId marks, gpu::ResourceId args,
                            gpu::ResourceId list, VkDescriptorSet reach_set,
                            const gpu::Buffer& args_buffer) {
    g.add_pass("tile_counts", {{args, Usage::transfer_dst}},
               [&, counts = args_buffer.handle()](VkCommandBuffer cmd) {
                 vkCmdUpdateBuffer(cmd, counts, 0, no_tiles.size() * sizeof(uint32_t),
                                   no_tiles.data());
               });
    g.add_pass("tile_reach",
               {{marks, Usage::compute_read},
                {args, Usage::compute_read_write},
                {list, Usage::compute_write}},
               [&, reach_set](VkCommandBuffer cmd) {
                 tile_reach_.dispatch(cmd, reach_set, &reach, sizeof reach, plane_tiles, 1, 64, 1);
               });
  };
  f.result = s.dilation_iterations % 2;
  // Dilation (with the tile lists it is gated by) is timed by its own submit so that the
  // stages can be reported apart.
  if (s.dilation_iterations > 0) {
    gpu::FrameGraph g;
    gpu::ResourceId mpi[2];
    for (int i = 0; i < 2; ++i)
      mpi[i] = g.import_image(i == 0 ? "mpi_a" : "mpi_b", f.mpi[i].handle(), f.mpi[i].aspect(),
                              i == 0 ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_UNDEFINED);
    const auto plane = import_general(g, "primary_plane", f.primary_plane);
    const auto occupancy = g.import_buffer("occupancy", f.occupancy.handle());
    const auto args = g.import_buffer("tile_args", f.tile_args.handle());
    const auto list = g.import_buffer("tile_list", f.tile_list.handle());
    add_tile_lists(g, occupancy, args, list, f.dilate_reach_set, f.tile_args);
    const gpu::ResourceId changed[2] = {g.import_buffer("changed_a", f.changed[0].handle()),
                                        g.import_buffer("changed_b", f.changed[1].handle())};
    for (int i = 0; i < s.dilation_iterations; ++i) {
      const int from = i % 2;
      g.add_pass("dilate_unchanged", {{changed[from], Usage::transfer_dst}},
                 [&, from](VkCommandBuffer cmd) {
                   vkCmdFillBuffer(cmd, f.changed[from].handle(), 0, VK_WHOLE_SIZE, 0);
                 });
      if (i > 0)  // the tiles next to those the iteration before changed
        add_tile_lists(g, changed[1 - from], args, list, f.change_reach_sets[1 - from],
                       f.tile_args);
      // Planes are independent: one pass dispatches them all.
      g.add_pass("dilate",
                 {{mpi[from], Usage::compute_read},
                  {plane, Usage::compute_read},
                  {args, Usage::indirect_read},
                  {list, Usage::compute_read},
                  {mpi[1 - from], Usage::compute_write},
                  {occupancy, Usage::compute_read_write},
                  {changed[from], Usage::compute_write}},
                 [&, from](VkCommandBuffer cmd) {
                   for (int p = 0; p < s.mpi_planes; ++p) {
                     const DilateParams d{f.size, f.tiles, f.mpi_origin(p), p, s.dilation_size / 2};
                     dilate_.dispatch_indirect(cmd, f.dilate_sets[from], &d, sizeof d,
                                               f.tile_args.handle(),
                                               VkDeviceSize(p) * 4 * sizeof(uint32_t));
                   }
                 });
    }
    g.mark_output(mpi[f.result], Usage::compute_read);
    g.mark_output(occupancy, Usage::compute_read_write);
    auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
    if (!ms) return ms.error();
    t.dilate_ms += ms.value();
  }

  gpu::FrameGraph k;
  const auto source = import_general(k, "mpi", f.mpi[f.result]);
  const auto focal = import_general(k, "focal", f.focal);
  const auto focal_depth = import_general(k, "focal_depth", f.focal_depth);
  const auto real_depth = import_general(k, "real_depth", f.real_depth);
  const auto occupancy = k.import_buffer("occupancy", f.occupancy.handle());
  const auto args = k.import_buffer("tile_args", f.tile_args.handle());
  const auto list = k.import_buffer("tile_list", f.tile_list.handle());
  add_tile_lists(k, occupancy, args, list, f.filter_reach_set, f.tile_args);
  // The tiles with colour, which the next frame empties (begin_mpi).
  const auto clear_args = k.import_buffer("clear_args", f.clear_args.handle());
  const auto clear_list = k.import_buffer("clear_list", f.clear_list.handle());
  add_tile_lists(k, occupancy, clear_args, clear_list, f.clear_reach_set, f.clear_args);
  k.mark_output(clear_args, Usage::compute_read_write);
  k.mark_output(clear_list, Usage::compute_write);
  // Sorted and spans: one dispatch per plane covering every focal image (spans after the
  // plane's row prefix sums); naive: one per plane and image.
  std::vector<FilterParams> dispatches;
  const int n = f.focal_images();
  const double tolerance_D = occlusion_tolerance_D(s);
  auto add = [&](int plane_index, int first, int count) {
    const double plane_D = mpi_plane_D(s, plane_index);
    dispatches.push_back({f.size, f.tiles, f.mpi_origin(plane_index), plane_index, first, count,
                          float(plane_D), float(plane_D + tolerance_D)});
  };
  if (s.filter == scene::CocFilter::naive) {
    for (int image_index = 0; image_index < n; ++image_index)
      for (int p = 0; p < s.mpi_planes; ++p)
        for (int j = 0; j < n; ++j)
          if (f.blur_table[size_t(p * n + j)].focal_image == image_index) add(p, p * n + j, 1);
  } else if (s.filter == scene::CocFilter::spans) {
    // Front to back ("under"), so that pixels made opaque by nearer planes skip the rest.
    for (int p = s.mpi_planes - 1; p >= 0; --p) add(p, p * n, n);
  } else {
    for (int p = 0; p < s.mpi_planes; ++p) add(p, p * n, n);
  }
  const bool spans = s.filter == scene::CocFilter::spans;
  const auto prefix = k.import_image("row_prefix", f.row_prefix.handle(), f.row_prefix.aspect());
  const auto distance =
      k.import_image("row_distance", f.row_distance.handle(), f.row_distance.aspect());
  const auto ranges = k.import_image("row_ranges", f.row_ranges.handle(), f.row_ranges.aspect());
  gpu::ComputePipeline& filter =
      f.setup.keep_depth ? (spans ? spans_filter_ : filter_)
                         : (spans ? spans_filter_without_depth_ : filter_without_depth_);
  for (const FilterParams& d : dispatches) {
    if (spans)
      k.add_pass("row_prefix",
                 {{source, Usage::compute_read},
                  {occupancy, Usage::compute_read},
                  {prefix, Usage::compute_write},
                  {distance, Usage::compute_read_write},
                  {ranges, Usage::compute_write}},
                 [&, d](VkCommandBuffer cmd) {
                   const RowPrefixParams r{f.size, f.tiles, d.plane_origin, d.plane};
                   row_prefix_.dispatch(cmd, f.row_prefix_sets[f.result], &r, sizeof r,
                                        uint32_t(f.size.y), 1, 64, 1);
                 });
    std::vector<gpu::Access> access = {{args, Usage::indirect_read},
                                       {list, Usage::compute_read},
                                       {real_depth, Usage::compute_read},
                                       {focal, Usage::compute_read_write},
                                       {focal_depth, Usage::compute_read_write}};
    if (spans) {  // the MPI only through its row prefix sums
      access.push_back({prefix, Usage::compute_read});
      access.push_back({distance, Usage::compute_read});
      access.push_back({ranges, Usage::compute_read});
    } else {
      access.push_back({source, Usage::compute_read});
    }
    k.add_pass(spans ? "coc_filter_spans" : "coc_filter", access,
               [&, d, spans](VkCommandBuffer cmd) {
                 filter.dispatch_indirect(cmd, spans ? f.spans_set : f.filter_sets[f.result], &d,
                                          sizeof d, f.tile_args.handle(),
                                          VkDeviceSize(d.plane) * 4 * sizeof(uint32_t));
               });
  }
  k.mark_output(focal, Usage::compute_read_write);
  k.mark_output(focal_depth, Usage::compute_read_write);
  auto ms = gpu::run_graph_timed(ctx_, k, timestamps_);
  if (!ms) return ms.error();
  t.filter_ms += ms.value();
  f.lists_cover_written_tiles = true;
  f.filtered = true;
  return core::ok_status();
}

core::Status FocalStackRenderer::ddc(Frame& f, ViewImages view, FocalStackTimings& t) {
  const auto& s = f.setup.settings;
  gpu::FrameGraph g;
  const auto color = import_general(g, "view_color", *view.color);
  const auto depth = import_general(g, "view_depth", *view.depth);
  const auto focal = g.import_image("focal", f.focal.handle(), f.focal.aspect());
  const VkDescriptorSet set = view_set(ddc_, view, f);
  const float coc_px_per_D =
      float(2.0 * coc_radius_px(f.setup.lens, 0.0, 1.0));  // diameter for 1 D of defocus
  std::vector<DdcParams> params;
  for (int i = 0; i < f.focal_images(); ++i)
    params.push_back({f.size, f.focal_shape.columns, i, float(f.setup.focus_D[size_t(i)]),
                      coc_px_per_D, s.mpi_near_D, s.mpi_far_D, f.tap_count});
  for (const DdcParams& p : params)
    g.add_pass(
        "ddc",
        {{color, Usage::compute_read}, {depth, Usage::compute_read}, {focal, Usage::compute_write}},
        [&, p](VkCommandBuffer cmd) {
          ddc_.dispatch(cmd, set, &p, sizeof p, uint32_t(f.size.x), uint32_t(f.size.y), 8, 8);
        });
  g.mark_output(focal, Usage::compute_read_write);
  auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
  if (!ms) return ms.error();
  t.filter_ms += ms.value();
  return core::ok_status();
}

core::Result<RenderedFocalStack> FocalStackRenderer::finish(Frame& f, const gpu::Image2D& atlas,
                                                            FocalStackTimings t) {
  RenderedFocalStack out;
  out.gpu = t;
  const gpu::AtlasCells focal_cells{f.focal_images(), f.focal_shape.columns, f.size.x, f.size.y};
  auto images = gpu::download_atlas(ctx_, atlas, VK_IMAGE_LAYOUT_GENERAL, focal_cells, 4);
  if (!images) return images.error();
  out.stack.images = std::move(images.value());
  out.stack.focus_D = f.setup.focus_D;
  if (f.filtered && f.setup.keep_depth) {
    auto depth = gpu::download_atlas(ctx_, f.focal_depth, VK_IMAGE_LAYOUT_GENERAL, focal_cells, 1);
    if (!depth) return depth.error();
    out.depth_D = std::move(depth.value());
  }
  if (f.setup.keep_mpi) {
    auto mpi = gpu::download_atlas(ctx_, f.mpi[f.result], VK_IMAGE_LAYOUT_GENERAL,
                                   {f.planes(), f.mpi_shape.columns, f.size.x, f.size.y}, 4);
    if (!mpi) return mpi.error();
    out.mpi = std::move(mpi.value());
    const auto* marks = static_cast<const uint32_t*>(f.occupancy.mapped());
    out.occupancy.assign(marks, marks + size_t(f.tiles.x) * f.tiles.y * f.planes());
  }
  return out;
}

core::Result<FocalStackRenderer::ViewImages> FocalStackRenderer::upload_view(size_t slot,
                                                                             const HostView& view,
                                                                             Frame& f) {
  if (slot >= std::size(host_color_))
    return make_error("at most " + std::to_string(std::size(host_color_)) + " host views");
  const auto& setup = f.setup;
  if (view.color.width != setup.width_px || view.color.height != setup.height_px ||
      view.color.channels != 4 || view.depth.width != setup.width_px ||
      view.depth.height != setup.height_px || view.depth.channels != 1)
    return make_error("view " + std::to_string(slot) +
                      " must be RGBA colour and 1-channel depth of " +
                      std::to_string(setup.width_px) + "x" + std::to_string(setup.height_px));
  // The depth goes into r of an RG32F image, as the rasterizer leaves it (renderer.cpp says
  // why): upload_atlas converts the channels as it copies.
  for (auto [target, host, format] :
       {std::tuple{&host_color_[slot], &view.color, VK_FORMAT_R32G32B32A32_SFLOAT},
        std::tuple{&host_depth_[slot], &view.depth, VK_FORMAT_R32G32_SFLOAT}}) {
    if (target->width() != uint32_t(host->width) || target->height() != uint32_t(host->height)) {
      auto img = gpu::Image2D::create(ctx_, uint32_t(host->width), uint32_t(host->height), format,
                                      VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT);
      if (!img) return img.error();
      *target = std::move(img.value());
      f.view_sets.clear();
    }
    if (auto s = gpu::upload_atlas(ctx_, *target, {host, 1}, 1, VK_IMAGE_LAYOUT_GENERAL); !s)
      return s.error();
  }
  return ViewImages{&host_color_[slot], &host_depth_[slot]};
}

core::Result<RenderedFocalStack> FocalStackRenderer::render_views(std::span<const HostView> views,
                                                                  const FocalStackSetup& setup) {
  if (auto s = validate(setup); !s) return s.error();
  if (views.empty()) return make_error("render_views needs at least the primary view");
  auto frame = frame_for(setup);
  if (!frame) return frame.error();
  Frame& f = *frame.value();
  FocalStackTimings t;
  for (size_t i = 0; i < views.size(); ++i) {
    auto images = upload_view(i, views[i], f);
    if (!images) return images.error();
    auto s = i == 0 ? begin_mpi(f, images.value(), t)
                    : warp_into_mpi(f, images.value(), views[i].offset_m, t);
    if (!s) return s.error();
  }
  if (auto s = dilate_and_filter(f, t); !s) return s.error();
  return finish(f, f.focal, t);
}

core::Result<RenderedFocalStack> FocalStackRenderer::render_ddc(const HostView& view,
                                                                const FocalStackSetup& setup) {
  if (auto s = validate(setup); !s) return s.error();
  auto frame = frame_for(setup);
  if (!frame) return frame.error();
  Frame& f = *frame.value();
  auto images = upload_view(0, view, f);
  if (!images) return images.error();
  FocalStackTimings t;
  if (auto s = ddc(f, images.value(), t); !s) return s.error();
  return finish(f, f.focal, t);
}

core::Result<RenderedFocalStack> FocalStackRenderer::render(
    scene::Scene& scene, scene::AssetCache& assets, scene::Eye eye, std::span<const double> focus_D,
    int width_px, int height_px, bool keep_mpi) {
  auto setup = focal_stack_setup(scene, eye, focus_D, width_px, height_px);
  if (!setup) return setup.error();
  setup.value().keep_mpi = keep_mpi;
  return render(scene, assets, eye, setup.value());
}

core::Result<RenderedFocalStack> FocalStackRenderer::render(scene::Scene& scene,
                                                            scene::AssetCache& assets,
                                                            scene::Eye eye,
                                                            const FocalStackSetup& setup) {
  if (auto s = validate(setup); !s) return s.error();
  if (!has_visible_content(scene))
    return make_error("nothing to render: the scene has no visible VirtualContent with a Mesh");
  const core::Entity camera_entity = find_camera(scene, eye);
  if (camera_entity.is_null())
    return make_error(std::string("the scene has no RigCamera for the ") + scene::eye_name(eye) +
                      " eye");
  auto camera = camera_view(scene, camera_entity, setup.width_px, setup.height_px);
  if (!camera) return camera.error();
  auto frame = frame_for(setup);
  if (!frame) return frame.error();
  Frame& f = *frame.value();
  const ViewCamera& centre = camera.value();

  std::vector<glm::vec2> secondary;
  switch (setup.settings.method) {
    case scene::FocalStackMethod::five: {
      // The aperture rim's diagonal points: the widest baseline inside the aperture.
      const float a = float(setup.lens.aperture_m / 2.0 / std::sqrt(2.0));
      secondary = {{-a, a}, {a, a}, {-a, -a}, {a, -a}};
      break;
    }
    case scene::FocalStackMethod::stereo: {
      const scene::Eye other = eye == scene::Eye::left ? scene::Eye::right : scene::Eye::left;
      const core::Entity other_camera = find_camera(scene, other);
      if (other_camera.is_null())
        return make_error(std::string("the stereo method needs a RigCamera for the ") +
                          scene::eye_name(other) + " eye");
      // Rendered with this camera's orientation and intrinsics from the other eye's centre.
      const glm::vec4 position = scene::world_matrix(scene.registry, other_camera)[3];
      secondary = {glm::vec2(centre.view * position)};
      break;
    }
    case scene::FocalStackMethod::ddc: {
      auto raster = renderer_.rasterize(scene, assets, centre, Draws::virtual_only);
      if (!raster) return raster.error();
      FocalStackTimings t;
      t.views = 1;
      t.views_ms = raster.value().gpu_ms;
      if (auto s = ddc(f, {raster.value().color, raster.value().linear_depth}, t); !s)
        return s.error();
      return finish(f, f.focal, t);
    }
    case scene::FocalStackMethod::accum:
      return render_accum(scene, assets, centre, f);
  }
  FocalStackTimings t;
  for (size_t i = 0; i <= secondary.size(); ++i) {
    const ViewCamera view = i == 0 ? centre : offset_view(centre, secondary[i - 1]);
    // Phantoms stay out of the views: they occlude through the real depth, per output pixel
    // after the blur; cut into the views they would leave a transparent rim in the blur of
    // virtual surfaces behind them.
    auto raster = renderer_.rasterize(scene, assets, view, Draws::virtual_only);
    if (!raster) return raster.error();
    ++t.views;
    t.views_ms += raster.value().gpu_ms;
    const ViewImages images{raster.value().color, raster.value().linear_depth};
    auto s = i == 0 ? begin_mpi(f, images, t) : warp_into_mpi(f, images, secondary[i - 1], t);
    if (!s) return s.error();
  }
  if (auto s = dilate_and_filter(f, t); !s) return s.error();
  return finish(f, f.focal, t);
}

std::vector<glm::vec2> aperture_grid(double aperture_m, int grid) {
  std::vector<glm::vec2> points;
  const double radius = aperture_m / 2.0;
  for (int j = 0; j < grid; ++j)
    for (int i = 0; i < grid; ++i) {
      const double u = ((i + 0.5) / grid - 0.5) * aperture_m;
      const double v = ((j + 0.5) / grid - 0.5) * aperture_m;
      if (u * u + v * v <= radius * radius || grid == 1) points.emplace_back(float(u), float(v));
    }
  return points;
}

core::Result<RenderedFocalStack> FocalStackRenderer::render_accum(scene::Scene& scene,
                                                                  scene::AssetCache& assets,
                                                                  const ViewCamera& centre,
                                                                  Frame& f) {
  FocalStackTimings t;
  if (f.accumulation.handle() == VK_NULL_HANDLE) {
    auto a = gpu::Image2D::create(ctx_, f.focal.width(), f.focal.height(),
                                  VK_FORMAT_R32G32B32A32_SFLOAT, atlas_usage);
    if (!a) return a.error();
    f.accumulation = std::move(a.value());
  }
  {
    gpu::FrameGraph g;
    const auto accumulation =
        g.import_image("accumulation", f.accumulation.handle(), f.accumulation.aspect());
    g.add_pass("clear", {{accumulation, Usage::transfer_dst}},
               [&](VkCommandBuffer cmd) { clear_image(cmd, f.accumulation); });
    g.mark_output(accumulation, Usage::compute_read_write);
    auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
    if (!ms) return ms.error();
  }
  const std::vector<glm::vec2> grid =
      aperture_grid(f.setup.lens.aperture_m, f.setup.settings.accum_grid);
  const int total = int(grid.size()) * f.focal_images();
  if (total >= 200)  // a long render (the evaluation's ground truth): say what it is doing
    core::log_info("accum: " + std::to_string(grid.size()) + " views x " +
                   std::to_string(f.focal_images()) + " focal images");
  for (int i = 0; i < f.focal_images(); ++i) {
    for (const glm::vec2& offset : grid) {
      auto raster =
          renderer_.rasterize(scene, assets, offset_view(centre, offset, f.setup.focus_D[size_t(i)]),
                              Draws::virtual_only);
      if (!raster) return raster.error();
      ++t.views;
      t.views_ms += raster.value().gpu_ms;
      const ViewImages view{raster.value().color, raster.value().linear_depth};
      const AccumulateParams params{f.size, f.focal_shape.columns, i, 1.0f / float(grid.size())};
      const VkDescriptorSet set = view_set(accumulate_, view, f);
      gpu::FrameGraph g;
      const auto color = import_general(g, "view_color", *view.color);
      const auto accumulation = import_general(g, "accumulation", f.accumulation);
      g.add_pass("accumulate",
                 {{color, Usage::compute_read}, {accumulation, Usage::compute_read_write}},
                 [&](VkCommandBuffer cmd) {
                   accumulate_.dispatch(cmd, set, &params, sizeof params, uint32_t(f.size.x),
                                        uint32_t(f.size.y), 8, 8);
                 });
      g.mark_output(accumulation, Usage::compute_read_write);
      auto ms = gpu::run_graph_timed(ctx_, g, timestamps_);
      if (!ms) return ms.error();
      t.views_ms += ms.value();
      if (t.views % 500 == 0)
        core::log_info("accum: " + std::to_string(t.views) + " / " + std::to_string(total) +
                       " views");
    }
  }
  return finish(f, f.accumulation, t);
}

}  // namespace mrfs::render
