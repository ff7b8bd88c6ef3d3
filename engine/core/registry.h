// Entity-component registry: generational entity ids and one sparse-set pool per component
// type. Components are plain structs; systems are free functions over views.
//
// Iteration safety: View::each() walks a snapshot of the candidate entities taken when it
// starts and re-checks each one before the callback, so the callback may create or destroy
// entities and add or remove components freely. Entities created during the walk are not
// visited; entities destroyed (or stripped of a viewed component) before their turn are skipped.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <tuple>
#include <typeindex>
#include <unordered_map>
#include <utility>
#include <vector>

#include "engine/core/entity.h"
#include "engine/core/result.h"

namespace mrfs::core {

class PoolBase {
 public:
  virtual ~PoolBase() = default;
  virtual bool contains(uint32_t index) const = 0;
  virtual void remove(uint32_t index) = 0;
  virtual size_t size() const = 0;
  virtual const std::vector<uint32_t>& indices() const = 0;
};

// Sparse set: sparse_[entity index] -> position in the dense arrays, or absent.
template <typename C>
class Pool final : public PoolBase {
 public:
  bool contains(uint32_t index) const override {
    return index < sparse_.size() && sparse_[index] != absent;
  }
  size_t size() const override { return dense_.size(); }
  const std::vector<uint32_t>& indices() const override { return dense_; }

  template <typename... Args>
  C& emplace(uint32_t index, Args&&... args) {
    MRFS_ASSERT(!contains(index), "component already present");
    if (index >= sparse_.size()) sparse_.resize(index + 1, absent);
    sparse_[index] = static_cast<uint32_t>(dense_.size());
    dense_.push_back(index);
    components_.push_back(C{std::forward<Args>(args)...});
    return components_.back();
  }

  C* find(uint32_t index) { return contains(index) ? &components_[sparse_[index]] : nullptr; }

  void remove(uint32_t index) override {
    if (!contains(index)) return;
    const uint32_t position = sparse_[index];
    const uint32_t last = dense_.back();
    // Swap-and-pop keeps the dense arrays packed.
    std::swap(components_[position], components_.back());
    dense_[position] = last;
    sparse_[last] = position;
    components_.pop_back();
    dense_.pop_back();
    sparse_[index] = absent;
  }

 private:
  static constexpr uint32_t absent = UINT32_MAX;
  std::vector<uint32_t> sparse_;
  std::vector<uint32_t> dense_;
  std::vector<C> components_;
};

class Registry;

template <typename... Cs>
class View {
 public:
  explicit View(Registry& registry) : registry_(registry) {}

  // Calls fn(Entity, Cs&...) for every live entity that has all of Cs. The references stay
  // valid until fn adds a component of one of the viewed types (the pool may then grow).
  template <typename Fn>
  void each(Fn&& fn);

  // Snapshot of the entities that currently match, in pool order.
  std::vector<Entity> entities();

 private:
  Registry& registry_;
};

class Registry {
 public:
  Registry() = default;
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;
  Registry(Registry&&) = default;
  Registry& operator=(Registry&&) = default;

  Entity create() {
    if (!free_.empty()) {
      const uint32_t index = free_.back();
      free_.pop_back();
      alive_[index] = true;
      ++alive_count_;
      return {index, generations_[index]};
    }
    const auto index = static_cast<uint32_t>(generations_.size());
    generations_.push_back(0);
    alive_.push_back(true);
    ++alive_count_;
    return {index, 0};
  }

  bool alive(Entity e) const {
    return e.index < generations_.size() && alive_[e.index] &&
           generations_[e.index] == e.generation;
  }

  void destroy(Entity e) {
    MRFS_ASSERT(alive(e), "destroy of a stale or null entity");
    for (auto& [type, pool] : pools_) pool->remove(e.index);
    alive_[e.index] = false;
    --alive_count_;
    // A slot whose generation would wrap is retired, never reused, so no old id can match it.
    if (generations_[e.index] == UINT32_MAX) return;
    ++generations_[e.index];
    free_.push_back(e.index);
  }

  size_t alive_count() const { return alive_count_; }

  // Every live entity, in index order.
  std::vector<Entity> entities() const {
    std::vector<Entity> out;
    for (uint32_t i = 0; i < generations_.size(); ++i)
      if (alive_[i]) out.push_back({i, generations_[i]});
    return out;
  }

  template <typename C, typename... Args>
  C& emplace(Entity e, Args&&... args) {
    MRFS_ASSERT(alive(e), "emplace on a stale or null entity");
    return pool<C>().emplace(e.index, std::forward<Args>(args)...);
  }

  template <typename C>
  bool has(Entity e) const {
    const PoolBase* p = find_pool(typeid(C));
    return alive(e) && p && p->contains(e.index);
  }

  template <typename C>
  C* try_get(Entity e) {
    if (!alive(e)) return nullptr;
    return pool<C>().find(e.index);
  }

  template <typename C>
  C& get(Entity e) {
    MRFS_ASSERT(alive(e), "get on a stale or null entity");
    C* c = pool<C>().find(e.index);
    MRFS_ASSERT(c != nullptr, std::string("entity has no component ") + typeid(C).name());
    return *c;
  }

  template <typename C>
  void remove(Entity e) {
    MRFS_ASSERT(alive(e), "remove on a stale or null entity");
    pool<C>().remove(e.index);
  }

  template <typename... Cs>
  View<Cs...> view() {
    return View<Cs...>(*this);
  }

  // Used by View: the entity id currently living in a slot.
  Entity entity_at(uint32_t index) const { return {index, generations_[index]}; }

  template <typename C>
  Pool<C>& pool() {
    auto& slot = pools_[typeid(C)];
    if (!slot) slot = std::make_unique<Pool<C>>();
    return static_cast<Pool<C>&>(*slot);
  }

 private:
  const PoolBase* find_pool(std::type_index type) const {
    auto it = pools_.find(type);
    return it == pools_.end() ? nullptr : it->second.get();
  }

  std::vector<uint32_t> generations_;
  std::vector<bool> alive_;
  std::vector<uint32_t> free_;
  size_t alive_count_ = 0;
  std::unordered_map<std::type_index, std::unique_ptr<PoolBase>> pools_;
};

template <typename... Cs>
std::vector<Entity> View<Cs...>::entities() {
  // Walk the smallest pool and test membership in the others.
  const PoolBase* pools[] = {&registry_.template pool<Cs>()...};
  const PoolBase* smallest =
      *std::min_element(std::begin(pools), std::end(pools),
                        [](const PoolBase* a, const PoolBase* b) { return a->size() < b->size(); });
  std::vector<Entity> out;
  out.reserve(smallest->size());
  for (uint32_t index : smallest->indices()) {
    if (std::all_of(std::begin(pools), std::end(pools),
                    [&](const PoolBase* p) { return p->contains(index); }))
      out.push_back(registry_.entity_at(index));
  }
  return out;
}

template <typename... Cs>
template <typename Fn>
void View<Cs...>::each(Fn&& fn) {
  for (Entity e : entities()) {
    if (!registry_.alive(e)) continue;
    auto components = std::make_tuple(registry_.template try_get<Cs>(e)...);
    bool complete = true;
    std::apply([&](auto*... c) { complete = ((c != nullptr) && ...); }, components);
    if (!complete) continue;
    std::apply([&](auto*... c) { fn(e, *c...); }, components);
  }
}

}  // namespace mrfs::core
