// keep_freed_memory: a frame's worth of large images, freed and made again, costs no new page
// faults (glibc would hand the memory back to the system and fault it in again).
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <vector>

#include "engine/core/memory.h"

namespace mrfs::core {
namespace {

long minor_page_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

// Eight images of 10 MB, each written, then all freed: like one frame's focal stack.
void one_frame_of_images() {
  std::vector<std::vector<float>> images;
  for (int i = 0; i < 8; ++i) images.emplace_back(2'500'000, float(i));
  ASSERT_EQ(images[7][1'000'000], 7.0f);
}

TEST(Memory, FreedFrameSizedImagesAreReusedWithoutPageFaults) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer brings its own allocator";
#endif
  keep_freed_memory();
  one_frame_of_images();
  const long before = minor_page_faults();
  for (int frame = 0; frame < 3; ++frame) one_frame_of_images();
  // Without it: about 3 x 8 x 2,441 pages (4 KiB) fault in again.
  EXPECT_LT(minor_page_faults() - before, 2000);
}

}  // namespace
}  // namespace mrfs::core
