// Lens schedule JSON.
#include "runtime/rig/lens_schedule.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto s = mrfs::rig::schedule_from_json(mrfs::fuzz::as_text(data, size), "fuzz.json");
  if (s) (void)mrfs::rig::schedule_to_json(s.value());
  return 0;
}
