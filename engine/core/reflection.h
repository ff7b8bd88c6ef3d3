// Component reflection: each component type registers its name and fields (name, kind,
// default, range, description). The scene serializer and the editor's inspector both walk
// these descriptions instead of knowing each component by hand.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "engine/core/registry.h"

namespace mrfs::core {

enum class FieldKind { boolean, integer, real, text, vec2, vec3, vec4, quat, entity, enumeration };

const char* field_kind_name(FieldKind kind);

// Enumerations travel as their index into FieldInfo::enum_names.
using FieldValue = std::variant<bool, int64_t, double, std::string, glm::vec2, glm::vec3, glm::vec4,
                                glm::quat, Entity>;

struct Range {
  double min;
  double max;
};

// What a text field names, for pickers: a glTF/GLB model, an image, a capture folder.
enum class AssetKind { none, model, image, capture };

struct FieldInfo {
  std::string name;
  std::string description;
  FieldKind kind;
  AssetKind asset = AssetKind::none;  // text fields that hold a path relative to the scene
  FieldValue default_value;
  std::optional<Range> range;  // for integer, real and the components of vectors
  std::vector<std::string> enum_names;
  std::function<FieldValue(const void*)> get;
  std::function<void(void*, const FieldValue&)> set;

  // Empty when value is acceptable for this field, else why not.
  std::string check(const FieldValue& value) const;
};

struct ComponentInfo {
  std::string name;
  std::vector<FieldInfo> fields;
  std::function<void*(Registry&, Entity)> emplace_default;
  std::function<void*(Registry&, Entity)> try_get;
  std::function<void(Registry&, Entity)> remove;

  const FieldInfo* field(const std::string& field_name) const;
};

namespace detail {
template <typename T>
constexpr FieldKind kind_of() {
  if constexpr (std::is_same_v<T, bool>)
    return FieldKind::boolean;
  else if constexpr (std::is_enum_v<T>)
    return FieldKind::enumeration;
  else if constexpr (std::is_integral_v<T>)
    return FieldKind::integer;
  else if constexpr (std::is_floating_point_v<T>)
    return FieldKind::real;
  else if constexpr (std::is_same_v<T, std::string>)
    return FieldKind::text;
  else if constexpr (std::is_same_v<T, glm::vec2>)
    return FieldKind::vec2;
  else if constexpr (std::is_same_v<T, glm::vec3>)
    return FieldKind::vec3;
  else if constexpr (std::is_same_v<T, glm::vec4>)
    return FieldKind::vec4;
  else if constexpr (std::is_same_v<T, glm::quat>)
    return FieldKind::quat;
  else if constexpr (std::is_same_v<T, Entity>)
    return FieldKind::entity;
  else
    static_assert(sizeof(T) == 0, "unsupported field type");
}

template <typename T>
FieldValue to_value(const T& v) {
  if constexpr (std::is_same_v<T, bool>)
    return v;
  else if constexpr (std::is_enum_v<T>)
    return static_cast<int64_t>(v);
  else if constexpr (std::is_integral_v<T>)
    return static_cast<int64_t>(v);
  else if constexpr (std::is_floating_point_v<T>)
    return static_cast<double>(v);
  else
    return v;
}

template <typename T>
T from_value(const FieldValue& value) {
  if constexpr (std::is_same_v<T, bool>)
    return std::get<bool>(value);
  else if constexpr (std::is_enum_v<T> || std::is_integral_v<T>)
    return static_cast<T>(std::get<int64_t>(value));
  else if constexpr (std::is_floating_point_v<T>)
    return static_cast<T>(std::get<double>(value));
  else
    return std::get<T>(value);
}
}  // namespace detail

template <typename C>
class ComponentBuilder {
 public:
  explicit ComponentBuilder(ComponentInfo& info) : info_(info) {}

  template <typename T>
  ComponentBuilder& field(std::string name, T C::*member, std::string description,
                          std::optional<Range> range = std::nullopt) {
    static_assert(!std::is_enum_v<T>, "use enumeration() for enum fields");
    add(std::move(name), member, std::move(description), range, {});
    return *this;
  }

  // A text field holding a path (relative to the scene) to an asset of that kind.
  ComponentBuilder& asset_path(std::string name, std::string C::*member, std::string description,
                               AssetKind kind) {
    add(std::move(name), member, std::move(description), std::nullopt, {});
    info_.fields.back().asset = kind;
    return *this;
  }

  template <typename T>
  ComponentBuilder& enumeration(std::string name, T C::*member, std::string description,
                                std::vector<std::string> names) {
    static_assert(std::is_enum_v<T>);
    const Range range{0.0, static_cast<double>(names.size()) - 1.0};
    add(std::move(name), member, std::move(description), range, std::move(names));
    return *this;
  }

 private:
  template <typename T>
  void add(std::string name, T C::*member, std::string description, std::optional<Range> range,
           std::vector<std::string> enum_names) {
    const C defaults{};
    FieldInfo f;
    f.name = std::move(name);
    f.description = std::move(description);
    f.kind = detail::kind_of<T>();
    f.default_value = detail::to_value(defaults.*member);
    f.range = range;
    f.enum_names = std::move(enum_names);
    f.get = [member](const void* c) { return detail::to_value(static_cast<const C*>(c)->*member); };
    f.set = [member](void* c, const FieldValue& v) {
      static_cast<C*>(c)->*member = detail::from_value<T>(v);
    };
    info_.fields.push_back(std::move(f));
  }

  ComponentInfo& info_;
};

// The set of reflected component types, in registration order (which is also the order the
// serializer writes them in).
class TypeRegistry {
 public:
  template <typename C>
  ComponentBuilder<C> add(std::string name) {
    ComponentInfo info;
    info.name = std::move(name);
    info.emplace_default = [](Registry& r, Entity e) -> void* { return &r.emplace<C>(e); };
    info.try_get = [](Registry& r, Entity e) -> void* { return r.try_get<C>(e); };
    info.remove = [](Registry& r, Entity e) { r.remove<C>(e); };
    components_.push_back(std::move(info));
    return ComponentBuilder<C>(components_.back());
  }

  const ComponentInfo* find(const std::string& name) const;
  const std::deque<ComponentInfo>& components() const { return components_; }

 private:
  // A deque keeps each ComponentInfo in place while later types are added.
  std::deque<ComponentInfo> components_;
};

}  // namespace mrfs::core
