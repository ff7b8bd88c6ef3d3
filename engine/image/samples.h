// What a source's samples were before they became linear floats: their bit depth and transfer
// function. A capture stores its frames at that depth (integer codes, losslessly compressed), so
// an 8-bit camera's frames take 2 bytes a sample on disk instead of 4, and read back as exactly
// the floats the source delivered: sources and readers decode codes with the one function here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/core/result.h"

namespace mrfs::image {

enum class Transfer {
  linear,  // code / max_code is linear light (camera raw)
  srgb,    // code / max_code is sRGB encoded (PNG and JPEG stills)
};
const char* transfer_name(Transfer transfer);
core::Result<Transfer> parse_transfer(const std::string& name);

struct SampleEncoding {
  int bits = 32;  // 8 or 16: integer codes; 32: float samples, stored as they are
  Transfer transfer = Transfer::linear;

  bool integer() const { return bits != 32; }
  uint32_t max_code() const { return bits > 0 && bits < 32 ? (1u << bits) - 1 : UINT32_MAX; }
  bool operator==(const SampleEncoding&) const = default;
};
// "8-bit srgb", "32-bit float": for logs and errors.
std::string describe(const SampleEncoding& encoding);
bool valid(const SampleEncoding& encoding);  // bits 8, 16 or 32; float samples are linear

// The linear value of an integer code: code / max_code through the transfer function.
float decode_sample(uint32_t code, const SampleEncoding& encoding);
// The code whose decoded value is nearest `linear` (clamped into the code range); the inverse of
// decode_sample for every code.
uint32_t encode_sample(float linear, const SampleEncoding& encoding);
// decode_sample of every code 0..max_code, for decoding whole images.
std::vector<float> decode_table(const SampleEncoding& encoding);

}  // namespace mrfs::image
