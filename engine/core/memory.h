// Process-wide memory settings for the programs (mrfs, mrfs-editor), set first thing in main.
#pragma once

namespace mrfs::core {

// A frame's focal stacks are tens of MB of images, made and freed every frame. glibc returns
// blocks that large to the system when they are freed, so each new one costs a page fault per
// 4 KiB page (about 40,000 a frame at 1024x602: half of the runtime loop's host time in
// render_mix on lavapipe). This keeps freed memory in the process for reuse instead.
void keep_freed_memory();

}  // namespace mrfs::core
