#include "engine/core/memory.h"

#include <malloc.h>

namespace mrfs::core {

void keep_freed_memory() {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);  // blocks below 256 MiB come from the heap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);    // which keeps up to 1 GiB it does not use
}

}  // namespace mrfs::core
