// The frame graph compiled without a device: ordering, culling and barrier placement.
#include <gtest/gtest.h>

#include "engine/gpu/frame_graph.h"

namespace mrfs::gpu {
namespace {

VkImage fake_image(uintptr_t n) {
  return reinterpret_cast<VkImage>(n);
}

std::vector<std::string> names(const FrameGraph& g) {
  std::vector<std::string> out;
  for (PassId p : g.order()) out.push_back(g.pass_name(p));
  return out;
}

TEST(FrameGraph, OrdersByDependencyAndCullsUnusedPasses) {
  FrameGraph g;
  auto color = g.import_image("color", fake_image(1), VK_IMAGE_ASPECT_COLOR_BIT);
  auto scratch = g.import_image("scratch", fake_image(2), VK_IMAGE_ASPECT_COLOR_BIT);
  auto out = g.import_image("out", fake_image(3), VK_IMAGE_ASPECT_COLOR_BIT);
  g.add_pass("raster", {{color, Usage::color_attachment}}, [](VkCommandBuffer) {});
  g.add_pass("debug", {{color, Usage::compute_read}, {scratch, Usage::compute_write}},
             [](VkCommandBuffer) {});  // nobody reads scratch: culled
  g.add_pass("composite", {{color, Usage::compute_read}, {out, Usage::compute_write}},
             [](VkCommandBuffer) {});
  g.mark_output(out, Usage::transfer_src);
  ASSERT_TRUE(g.compile());
  EXPECT_EQ(names(g), (std::vector<std::string>{"raster", "composite"}));
}

TEST(FrameGraph, PlacesTransitionsAndMemoryBarriers) {
  FrameGraph g;
  auto color = g.import_image("color", fake_image(1), VK_IMAGE_ASPECT_COLOR_BIT);
  auto bg = g.import_image("bg", fake_image(2), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_GENERAL);
  auto out = g.import_image("out", fake_image(3), VK_IMAGE_ASPECT_COLOR_BIT);
  auto raster = g.add_pass("raster", {{color, Usage::color_attachment}}, [](VkCommandBuffer) {});
  auto comp = g.add_pass(
      "composite",
      {{color, Usage::compute_read}, {bg, Usage::compute_read}, {out, Usage::compute_write}},
      [](VkCommandBuffer) {});
  g.mark_output(out, Usage::transfer_src);
  ASSERT_TRUE(g.compile());

  // raster: colour from UNDEFINED to attachment, nothing to wait for.
  ASSERT_EQ(g.barriers_before(raster).size(), 1u);
  const Barrier& b0 = g.barriers_before(raster)[0];
  EXPECT_EQ(b0.resource, color);
  EXPECT_EQ(b0.old_layout, VK_IMAGE_LAYOUT_UNDEFINED);
  EXPECT_EQ(b0.new_layout, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL);
  EXPECT_EQ(b0.src_stage, VK_PIPELINE_STAGE_2_NONE);

  // composite: colour read after the attachment write (transition + memory dependency), the
  // already-GENERAL background needs nothing, out goes UNDEFINED -> GENERAL.
  const auto& before = g.barriers_before(comp);
  ASSERT_EQ(before.size(), 2u);
  EXPECT_EQ(before[0].resource, color);
  EXPECT_EQ(before[0].old_layout, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL);
  EXPECT_EQ(before[0].new_layout, VK_IMAGE_LAYOUT_GENERAL);
  EXPECT_EQ(before[0].src_stage, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT);
  EXPECT_EQ(before[0].src_access, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  EXPECT_EQ(before[0].dst_stage, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
  EXPECT_EQ(before[0].dst_access, VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
  EXPECT_EQ(before[1].resource, out);
  EXPECT_EQ(before[1].new_layout, VK_IMAGE_LAYOUT_GENERAL);

  // After the graph: out made readable by a transfer.
  ASSERT_EQ(g.final_barriers().size(), 1u);
  EXPECT_EQ(g.final_barriers()[0].resource, out);
  EXPECT_EQ(g.final_barriers()[0].src_access, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
  EXPECT_EQ(g.final_barriers()[0].new_layout, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
  EXPECT_EQ(g.final_layout(out), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
  EXPECT_EQ(g.final_layout(bg), VK_IMAGE_LAYOUT_GENERAL);
}

TEST(FrameGraph, ReadsAfterReadsNeedNoBarrierButAWriteAfterReadsWaits) {
  FrameGraph g;
  auto buf = g.import_buffer("buf", VK_NULL_HANDLE);
  auto a = g.import_image("a", fake_image(1), VK_IMAGE_ASPECT_COLOR_BIT);
  auto b = g.import_image("b", fake_image(2), VK_IMAGE_ASPECT_COLOR_BIT);
  auto fill = g.add_pass("fill", {{buf, Usage::compute_write}}, [](VkCommandBuffer) {});
  auto r1 = g.add_pass("read1", {{buf, Usage::compute_read}, {a, Usage::compute_write}},
                       [](VkCommandBuffer) {});
  auto r2 = g.add_pass("read2", {{buf, Usage::compute_read}, {b, Usage::compute_write}},
                       [](VkCommandBuffer) {});
  auto refill = g.add_pass("refill", {{buf, Usage::compute_write}}, [](VkCommandBuffer) {});
  g.mark_output(a, Usage::transfer_src);
  g.mark_output(b, Usage::transfer_src);
  g.mark_output(buf, Usage::compute_read);
  ASSERT_TRUE(g.compile());
  EXPECT_EQ(names(g), (std::vector<std::string>{"fill", "read1", "read2", "refill"}));
  EXPECT_TRUE(g.barriers_before(fill).empty()) << "a buffer's first write waits for nothing";
  auto barrier_on = [&](PassId p, ResourceId r) -> const Barrier* {
    for (const Barrier& x : g.barriers_before(p))
      if (x.resource == r) return &x;
    return nullptr;
  };
  const Barrier* raw = barrier_on(r1, buf);
  ASSERT_NE(raw, nullptr);
  EXPECT_EQ(raw->src_access, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
  EXPECT_EQ(barrier_on(r2, buf), nullptr) << "second read: the first read's barrier covers it";
  const Barrier* war = barrier_on(refill, buf);
  ASSERT_NE(war, nullptr);
  EXPECT_EQ(war->src_stage, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
  EXPECT_EQ(war->src_access, VK_ACCESS_2_NONE) << "write-after-read is an execution dependency";
}

TEST(FrameGraph, AReadInAnotherStageWaitsForTheWriteAgain) {
  FrameGraph g;
  auto buf = g.import_buffer("vertices", VK_NULL_HANDLE);
  auto out = g.import_image("out", fake_image(1), VK_IMAGE_ASPECT_COLOR_BIT);
  g.add_pass("generate", {{buf, Usage::compute_write}}, [](VkCommandBuffer) {});
  g.add_pass("measure", {{buf, Usage::compute_read}, {out, Usage::compute_write}},
             [](VkCommandBuffer) {});
  auto draw = g.add_pass("draw", {{buf, Usage::vertex_buffer}, {out, Usage::color_attachment}},
                         [](VkCommandBuffer) {});
  g.mark_output(out, Usage::transfer_src);
  ASSERT_TRUE(g.compile());
  const Barrier* on_buf = nullptr;
  for (const Barrier& b : g.barriers_before(draw))
    if (b.resource == buf) on_buf = &b;
  ASSERT_NE(on_buf, nullptr) << "the compute read's barrier does not cover the vertex stage";
  EXPECT_EQ(on_buf->src_stage, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
  EXPECT_EQ(on_buf->src_access, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
  EXPECT_EQ(on_buf->dst_stage, VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT);
}

TEST(FrameGraph, IndependentPassesKeepDeclarationOrderAndWriteAfterWriteIsOrdered) {
  FrameGraph g;
  auto x = g.import_image("x", fake_image(1), VK_IMAGE_ASPECT_COLOR_BIT);
  auto y = g.import_image("y", fake_image(2), VK_IMAGE_ASPECT_COLOR_BIT);
  g.add_pass("y1", {{y, Usage::compute_write}}, [](VkCommandBuffer) {});
  g.add_pass("x1", {{x, Usage::compute_write}}, [](VkCommandBuffer) {});
  auto x2 = g.add_pass("x2", {{x, Usage::compute_read_write}}, [](VkCommandBuffer) {});
  g.mark_output(x, Usage::transfer_src);
  g.mark_output(y, Usage::transfer_src);
  ASSERT_TRUE(g.compile());
  EXPECT_EQ(names(g), (std::vector<std::string>{"y1", "x1", "x2"}));
  ASSERT_EQ(g.barriers_before(x2).size(), 1u);
  EXPECT_EQ(g.barriers_before(x2)[0].src_access, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
  EXPECT_EQ(g.barriers_before(x2)[0].old_layout, VK_IMAGE_LAYOUT_GENERAL);
  EXPECT_EQ(g.barriers_before(x2)[0].new_layout, VK_IMAGE_LAYOUT_GENERAL);
}

}  // namespace
}  // namespace mrfs::gpu
