#include "engine/image/samples.h"

#include <algorithm>
#include <cmath>

#include "engine/image/image.h"

namespace mrfs::image {

const char* transfer_name(Transfer transfer) {
  return transfer == Transfer::srgb ? "srgb" : "linear";
}

core::Result<Transfer> parse_transfer(const std::string& name) {
  if (name == "linear") return Transfer::linear;
  if (name == "srgb") return Transfer::srgb;
  return core::make_error("transfer \"" + name + "\" is not linear or srgb");
}

std::string describe(const SampleEncoding& e) {
  return std::to_string(e.bits) + "-bit " + (e.integer() ? transfer_name(e.transfer) : "float");
}

bool valid(const SampleEncoding& e) {
  return e.bits == 8 || e.bits == 16 || (e.bits == 32 && e.transfer == Transfer::linear);
}

float decode_sample(uint32_t code, const SampleEncoding& e) {
  const float v = float(code) / float(e.max_code());
  return e.transfer == Transfer::srgb ? srgb_to_linear(v) : v;
}

uint32_t encode_sample(float linear, const SampleEncoding& e) {
  const float v = e.transfer == Transfer::srgb ? linear_to_srgb(linear) : linear;
  if (!(v > 0)) return 0;  // NaN too: it would pass through clamp into an undefined cast
  return uint32_t(std::round(std::min(v, 1.0f) * float(e.max_code())));
}

std::vector<float> decode_table(const SampleEncoding& e) {
  std::vector<float> table(size_t(e.max_code()) + 1);
  for (uint32_t c = 0; c <= e.max_code(); ++c) table[c] = decode_sample(c, e);
  return table;
}

}  // namespace mrfs::image
