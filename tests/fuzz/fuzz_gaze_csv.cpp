// Gaze CSV, Pupil Player exports and plain t_s,vergence_D traces.
#include "runtime/display/gaze.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto csv = mrfs::fuzz::as_file(data, size, "gaze.csv");
  auto gaze = mrfs::display::RecordedGaze::load(csv);
  if (gaze) (void)gaze.value()->sample_at(0);
  return 0;
}
