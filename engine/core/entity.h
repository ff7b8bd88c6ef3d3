// Entity ids: an index into the registry's slots plus the generation of that slot.
// Destroying an entity bumps its slot's generation, so an old id held elsewhere is detected
// as stale instead of silently naming whatever entity reuses the slot.
#pragma once

#include <cstdint>
#include <functional>

namespace mrfs::core {

struct Entity {
  uint32_t index = UINT32_MAX;
  uint32_t generation = 0;

  bool is_null() const { return index == UINT32_MAX; }
  friend bool operator==(Entity, Entity) = default;
};

inline constexpr Entity null_entity{};

}  // namespace mrfs::core

template <>
struct std::hash<mrfs::core::Entity> {
  size_t operator()(mrfs::core::Entity e) const noexcept {
    return std::hash<uint64_t>{}((uint64_t(e.generation) << 32) | e.index);
  }
};
