// Display layout JSON.
#include "runtime/display/layout.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto layout = mrfs::display::layout_from_json(mrfs::fuzz::as_text(data, size), "fuzz.json");
  if (layout) (void)mrfs::display::layout_to_json(layout.value());
  return 0;
}
