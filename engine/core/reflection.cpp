#include "engine/core/reflection.h"

#include <cmath>

namespace mrfs::core {

const char* field_kind_name(FieldKind kind) {
  switch (kind) {
    case FieldKind::boolean:
      return "bool";
    case FieldKind::integer:
      return "int";
    case FieldKind::real:
      return "float";
    case FieldKind::text:
      return "string";
    case FieldKind::vec2:
      return "vec2";
    case FieldKind::vec3:
      return "vec3";
    case FieldKind::vec4:
      return "vec4";
    case FieldKind::quat:
      return "quat";
    case FieldKind::entity:
      return "entity";
    case FieldKind::enumeration:
      return "enum";
  }
  return "?";
}

namespace {
std::vector<double> numbers_of(const FieldValue& value) {
  if (auto* i = std::get_if<int64_t>(&value)) return {static_cast<double>(*i)};
  if (auto* d = std::get_if<double>(&value)) return {*d};
  if (auto* v = std::get_if<glm::vec2>(&value)) return {v->x, v->y};
  if (auto* v = std::get_if<glm::vec3>(&value)) return {v->x, v->y, v->z};
  if (auto* v = std::get_if<glm::vec4>(&value)) return {v->x, v->y, v->z, v->w};
  if (auto* q = std::get_if<glm::quat>(&value)) return {q->x, q->y, q->z, q->w};
  return {};
}
}  // namespace

std::string FieldInfo::check(const FieldValue& value) const {
  if (value.index() != default_value.index())
    return std::string("expected a value of type ") + field_kind_name(kind);
  for (double x : numbers_of(value)) {
    if (!std::isfinite(x)) return "value is not a finite number";
    if (range && (x < range->min || x > range->max))
      return "value " + std::to_string(x) + " outside [" + std::to_string(range->min) + ", " +
             std::to_string(range->max) + "]";
  }
  return {};
}

const FieldInfo* ComponentInfo::field(const std::string& field_name) const {
  for (const FieldInfo& f : fields)
    if (f.name == field_name) return &f;
  return nullptr;
}

const ComponentInfo* TypeRegistry::find(const std::string& name) const {
  for (const ComponentInfo& c : components_)
    if (c.name == name) return &c;
  return nullptr;
}

}  // namespace mrfs::core
