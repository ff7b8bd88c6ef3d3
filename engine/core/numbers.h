// Numbers read from outside (files, devices, the network) converted to integers: a double
// outside the integer's range has no conversion (C++ leaves it undefined), so it is refused.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>

namespace mrfs::core {

// v as an int64 (rounded to nearest), if it is finite and within int64's range.
inline std::optional<int64_t> to_int64(double v) {
  if (!std::isfinite(v) || v < -9.2e18 || v > 9.2e18) return std::nullopt;
  return int64_t(std::llround(v));
}

}  // namespace mrfs::core
