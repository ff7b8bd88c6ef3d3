// Bytes from the lens hardware: an Optotune Lens Driver 4 reply checked against each query the
// driver makes (its header, payload and CRC), and a SCPI generator's reply stream cut into
// lines and read as the error queue's answer, as the drivers do with what a port delivers.
#include <cstdint>
#include <span>
#include <string>

#include "runtime/rig/optotune_driver.h"
#include "runtime/rig/scpi.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> reply(data, size);
  const struct {
    const char* header;
    size_t payload;
  } queries[] = {{"MCA", 0}, {"MDA", 0}, {"PD", 2}, {"A", 2}, {"TA", 2}};
  for (const auto& q : queries) {
    auto r = mrfs::rig::check_optotune_reply(reply, q.header, q.payload, "fuzz");
    if (r && r.value().size() != q.payload) __builtin_trap();  // a reply of the wrong length passed
  }
  std::string pending = mrfs::fuzz::as_text(data, size);
  while (auto line = mrfs::rig::take_reply_line(pending))
    (void)mrfs::rig::check_error_reply(*line, "fuzz");
  return 0;
}
