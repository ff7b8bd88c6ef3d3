// The Vulkan device on lavapipe with validation: resources, a compute kernel against its C++
// reference, timestamps, and that validation errors are really caught.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <glm/gtc/packing.hpp>

#include "engine/gpu/frame_graph.h"
#include "engine/gpu/pipeline.h"
#include "engine/gpu/resources.h"
#include "shaders/composite_comp.h"
#include "tests/support/test_support.h"

namespace mrfs::gpu {
namespace {

image::Image pattern(int w, int h, float seed) {
  image::Image img(w, h, 4);
  for (size_t i = 0; i < img.pixels.size(); ++i)
    img.pixels[i] = float((i * 7919 + size_t(seed * 1000)) % 1000) / 1000.0f;
  return img;
}

TEST(Device, UploadAndDownloadRoundTrip) {
  Context& ctx = test::gpu_context();
  for (VkFormat f : {VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R32_SFLOAT}) {
    const int c = channels_of(f);
    auto img = Image2D::create(ctx, 128, 76, f,
                               VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT);
    ASSERT_TRUE(img) << img.error().message;
    image::Image host(128, 76, c);
    for (size_t i = 0; i < host.pixels.size(); ++i) host.pixels[i] = float(i) * 0.25f;
    ASSERT_TRUE(upload(ctx, img.value(), host, VK_IMAGE_LAYOUT_GENERAL));
    auto back = download(ctx, img.value(), VK_IMAGE_LAYOUT_GENERAL);
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back.value().pixels, host.pixels);
  }
  test::expect_no_validation_errors();
}

// Three RGB images into a 2-column RGBA atlas (a cell left empty), and back as RGB and RGBA, in
// float and half texels: each lands in its own cell, gets alpha 1, and comes back as it was.
// Every half float, in runs that are not a multiple of the eight the fast path takes at once,
// decodes to the value the software conversion gives (NaNs to a NaN).
TEST(Device, HalfTexelsDecodeExactly) {
  std::vector<uint16_t> halves(65536 + 3);
  for (size_t i = 0; i < halves.size(); ++i) halves[i] = uint16_t(i);
  std::vector<float> values(halves.size());
  halves_to_floats(halves.data(), halves.size(), values.data());
  for (size_t i = 0; i < halves.size(); ++i) {
    const float expected = glm::unpackHalf1x16(halves[i]);
    if (std::isnan(expected))
      EXPECT_TRUE(std::isnan(values[i])) << i;
    else
      ASSERT_EQ(std::memcmp(&values[i], &expected, sizeof(float)), 0)
          << "half " << i << ": " << values[i] << " for " << expected;
  }
}

TEST(Device, AtlasUploadAndDownloadPlaceEachImageInItsCell) {
  Context& ctx = test::gpu_context();
  const int w = 12, h = 7;
  std::vector<image::Image> rgb;
  for (int i = 0; i < 3; ++i) {
    image::Image img(w, h, 3);
    for (size_t k = 0; k < img.pixels.size(); ++k) img.pixels[k] = float(i * 1000 + int(k)) / 4096.0f;
    rgb.push_back(img);
  }
  for (VkFormat f : {VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R16G16B16A16_SFLOAT}) {
    auto atlas = Image2D::create(ctx, 2 * w, 2 * h, f,
                                 VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT);
    ASSERT_TRUE(atlas) << atlas.error().message;
    ASSERT_TRUE(upload_atlas(ctx, atlas.value(), rgb, 2, VK_IMAGE_LAYOUT_GENERAL));
    const float step = f == VK_FORMAT_R16G16B16A16_SFLOAT ? 1.0f / 1024.0f : 0.0f;
    auto back = download_atlas(ctx, atlas.value(), VK_IMAGE_LAYOUT_GENERAL, {3, 2, w, h}, 3);
    ASSERT_TRUE(back) << back.error().message;
    ASSERT_EQ(back.value().size(), 3u);
    for (int i = 0; i < 3; ++i)
      for (size_t k = 0; k < rgb[size_t(i)].pixels.size(); ++k)
        ASSERT_NEAR(back.value()[size_t(i)].pixels[k], rgb[size_t(i)].pixels[k], step)
            << "image " << i << " value " << k;
    // The whole atlas: image 1 is the top-right cell, image 2 the bottom-left one, with alpha 1.
    auto whole = download(ctx, atlas.value(), VK_IMAGE_LAYOUT_GENERAL);
    ASSERT_TRUE(whole) << whole.error().message;
    EXPECT_NEAR(whole.value().at(w + 3, 2, 1), rgb[1].at(3, 2, 1), step);
    EXPECT_NEAR(whole.value().at(5, h + 4, 0), rgb[2].at(5, 4, 0), step);
    EXPECT_EQ(whole.value().at(w + 3, 2, 3), 1.0f);
  }
  // Cells that do not fit, and images of another size, are errors that say so.
  auto small = Image2D::create(ctx, w, h, VK_FORMAT_R32_SFLOAT,
                               VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT);
  ASSERT_TRUE(small) << small.error().message;
  auto too_many = upload_atlas(ctx, small.value(), rgb, 1, VK_IMAGE_LAYOUT_GENERAL);
  ASSERT_FALSE(too_many);
  EXPECT_NE(too_many.error().message.find("do not fit"), std::string::npos)
      << too_many.error().message;
  const std::vector<image::Image> mixed_sizes = {image::Image(w, h, 1), image::Image(w, 3, 1)};
  EXPECT_FALSE(upload_atlas(ctx, small.value(), mixed_sizes, 1, VK_IMAGE_LAYOUT_GENERAL));
  EXPECT_FALSE(download_atlas(ctx, small.value(), VK_IMAGE_LAYOUT_GENERAL, {2, 1, w, h}, 1));
  test::expect_no_validation_errors();
}

// C++ reference of shaders/composite.comp: out = c + (1 - c.a) * bg, alpha 1.
image::Image composite_reference(const image::Image& c, const image::Image& bg) {
  image::Image out(c.width, c.height, 4, 1.0f);
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x)
      for (int k = 0; k < 3; ++k)
        out.at(x, y, k) = c.at(x, y, k) + (1.0f - c.at(x, y, 3)) * bg.at(x, y, k);
  return out;
}

// shaders/composite.comp: colour, background, result, all storage images.
core::Result<ComputePipeline> composite_pipeline(Context& ctx) {
  const DescriptorBinding image{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_SHADER_STAGE_COMPUTE_BIT};
  const DescriptorBinding bindings[3] = {image, image, image};
  return ComputePipeline::create(ctx, shaders::composite_comp, bindings, 0);
}

TEST(Device, CompositeKernelMatchesReference) {
  Context& ctx = test::gpu_context();
  const int w = 128, h = 76;  // not a multiple of the 8x8 groups in y
  auto pipeline = composite_pipeline(ctx);
  ASSERT_TRUE(pipeline) << pipeline.error().message;
  const VkImageUsageFlags usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT |
                                  VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  auto c = Image2D::create(ctx, w, h, VK_FORMAT_R32G32B32A32_SFLOAT, usage);
  auto bg = Image2D::create(ctx, w, h, VK_FORMAT_R32G32B32A32_SFLOAT, usage);
  auto out = Image2D::create(ctx, w, h, VK_FORMAT_R32G32B32A32_SFLOAT, usage);
  ASSERT_TRUE(c && bg && out);
  image::Image hc = pattern(w, h, 0.1f), hbg = pattern(w, h, 0.7f);
  for (size_t i = 0; i < hc.pixels.size(); i += 4)  // premultiplied: colour <= alpha
    for (int k = 0; k < 3; ++k) hc.pixels[i + size_t(k)] *= hc.pixels[i + 3];
  ASSERT_TRUE(upload(ctx, c.value(), hc, VK_IMAGE_LAYOUT_GENERAL));
  ASSERT_TRUE(upload(ctx, bg.value(), hbg, VK_IMAGE_LAYOUT_GENERAL));
  auto set = pipeline.value().descriptors().allocate();
  ASSERT_TRUE(set);
  DescriptorWriter()
      .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, c.value().view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, bg.value().view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(2, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, out.value().view(), VK_IMAGE_LAYOUT_GENERAL)
      .update(ctx, set.value());
  auto timestamps = TimestampQueries::create(ctx, 2);
  ASSERT_TRUE(timestamps);
  ASSERT_TRUE(ctx.submit_and_wait([&](VkCommandBuffer cmd) {
    timestamps.value().reset(cmd);
    transition(cmd, out.value(), VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL);
    timestamps.value().write(cmd, 0, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT);
    pipeline.value().dispatch(cmd, set.value(), nullptr, 0, w, h, 8, 8);
    timestamps.value().write(cmd, 1, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT);
  }));
  auto ms = timestamps.value().elapsed_ms(0, 1);
  ASSERT_TRUE(ms);
  EXPECT_GT(ms.value(), 0.0);  // the dispatch took time, and a plausible amount
  EXPECT_LT(ms.value(), 10000.0);
  auto got = download(ctx, out.value(), VK_IMAGE_LAYOUT_GENERAL);
  ASSERT_TRUE(got);
  const image::Image expected = composite_reference(hc, hbg);
  for (size_t i = 0; i < expected.pixels.size(); ++i)
    ASSERT_NEAR(got.value().pixels[i], expected.pixels[i], 1e-6) << "value " << i;
  test::expect_no_validation_errors();
}

// lavapipe runs a submit's work inside the submit, and its timestamps miss some of it (the focal
// stack's occupancy pass, 125 ms at 1024x602, was timed as 1 ms), so on a CPU device a graph is
// timed by the wall clock of its submit, recording included; on a GPU by its timestamps, which
// leave the host's recording out. A pass whose recording sleeps tells the two apart.
TEST(Device, OnACpuDeviceAGraphIsTimedByTheWallClock) {
  Context& ctx = test::gpu_context();
  const int w = 64, h = 64;
  auto pipeline = composite_pipeline(ctx);
  ASSERT_TRUE(pipeline) << pipeline.error().message;
  std::vector<Image2D> images;  // colour, background, result
  for (int i = 0; i < 3; ++i) {
    auto img = Image2D::create(ctx, w, h, VK_FORMAT_R32G32B32A32_SFLOAT,
                               VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT);
    ASSERT_TRUE(img) << img.error().message;
    ASSERT_TRUE(upload(ctx, img.value(), pattern(w, h, 0.1f * float(i)), VK_IMAGE_LAYOUT_GENERAL));
    images.push_back(std::move(img.value()));
  }
  auto set = pipeline.value().descriptors().allocate();
  ASSERT_TRUE(set);
  DescriptorWriter w_set;
  for (uint32_t i = 0; i < 3; ++i)
    w_set.image(i, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, images[i].view(), VK_IMAGE_LAYOUT_GENERAL);
  w_set.update(ctx, set.value());
  FrameGraph g;
  std::vector<ResourceId> ids;
  for (size_t i = 0; i < images.size(); ++i)
    ids.push_back(g.import_image("image_" + std::to_string(i), images[i].handle(),
                                 images[i].aspect(), VK_IMAGE_LAYOUT_GENERAL));
  constexpr double sleep_ms = 40;
  g.add_pass("composite",
             {{ids[0], Usage::compute_read}, {ids[1], Usage::compute_read},
              {ids[2], Usage::compute_write}},
             [&](VkCommandBuffer cmd) {
               std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(sleep_ms));
               pipeline.value().dispatch(cmd, set.value(), nullptr, 0, w, h, 8, 8);
             });
  g.mark_output(ids[2], Usage::compute_read);
  auto timestamps = TimestampQueries::create(ctx, 2);
  ASSERT_TRUE(timestamps);
  auto ms = run_graph_timed(ctx, g, timestamps.value());
  ASSERT_TRUE(ms) << ms.error().message;
  if (ctx.cpu_device()) {
    EXPECT_GE(ms.value(), sleep_ms);
  } else {
    EXPECT_LT(ms.value(), sleep_ms);
  }
  test::expect_no_validation_errors();
}

TEST(Device, ValidationErrorsAreCounted) {
  // A separate context so the deliberate error does not fail the shared one.
  ContextOptions options;
  options.validation = true;
  auto ctx = Context::create(options);
  ASSERT_TRUE(ctx) << ctx.error().message;
  ASSERT_TRUE(ctx.value()->validation_enabled());
  // A buffer of size 0 is invalid usage (VUID-VkBufferCreateInfo-size-00912).
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = 0;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer b = VK_NULL_HANDLE;
  if (vkCreateBuffer(ctx.value()->device(), &info, nullptr, &b) == VK_SUCCESS && b)
    vkDestroyBuffer(ctx.value()->device(), b, nullptr);
  EXPECT_GE(ctx.value()->validation_error_count(), 1u);
}

// A submission the GPU never finishes (it waits on an event that only the host sets) ends in a
// clear error after the submit timeout instead of a hang; the context is lost from then on, and
// once the work is let go it is destroyed cleanly, without validation errors.
TEST(Device, AHungSubmissionIsAnErrorNotAHang) {
  ContextOptions options;
  options.validation = true;
  auto made = Context::create(options);
  ASSERT_TRUE(made) << made.error().message;
  Context& ctx = *made.value();
  ctx.set_submit_timeout(std::chrono::milliseconds(200));
  VkEventCreateInfo event_info{VK_STRUCTURE_TYPE_EVENT_CREATE_INFO};
  VkEvent event = VK_NULL_HANDLE;
  ASSERT_EQ(vkCreateEvent(ctx.device(), &event_info, nullptr, &event), VK_SUCCESS);
  const auto start = std::chrono::steady_clock::now();
  const core::Status hung = ctx.submit_and_wait([&](VkCommandBuffer cmd) {
    vkCmdWaitEvents(cmd, 1, &event, VK_PIPELINE_STAGE_HOST_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                    0, nullptr, 0, nullptr, 0, nullptr);
  });
  const auto waited = std::chrono::steady_clock::now() - start;
  ASSERT_FALSE(hung);
  EXPECT_NE(hung.error().message.find("the GPU did not finish within 200"), std::string::npos)
      << hung.error().message;
  EXPECT_LT(waited, std::chrono::seconds(30)) << "bounded by the timeout (generous margin)";
  EXPECT_TRUE(ctx.lost());
  const core::Status after = ctx.submit_and_wait([](VkCommandBuffer) {});
  ASSERT_FALSE(after);
  EXPECT_NE(after.error().message.find("lost earlier"), std::string::npos) << after.error().message;
  vkSetEvent(ctx.device(), event);  // lets the hung work end, so the context can be destroyed
  vkDeviceWaitIdle(ctx.device());
  vkDestroyEvent(ctx.device(), event, nullptr);
  EXPECT_EQ(ctx.validation_error_count(), 0u) << (ctx.validation_messages().empty()
                                                      ? ""
                                                      : ctx.validation_messages().front());
}

}  // namespace
}  // namespace mrfs::gpu
