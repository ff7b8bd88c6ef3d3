#include "engine/scene/scene_file.h"

#include <charconv>
#include <cstdlib>
#include <optional>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"

namespace mrfs::scene {
namespace fs = std::filesystem;
using core::Entity;
using core::FieldKind;
using core::FieldValue;
using core::make_error;
using json = nlohmann::ordered_json;

namespace {
// The shortest decimal that reads back as the same float ("0.1", not "0.10000000149011612").
json float_json(float f) {
  char buf[32];
  auto end = std::to_chars(buf, buf + sizeof buf, f).ptr;
  return std::strtod(std::string(buf, end).c_str(), nullptr);
}

json vector_json(const float* v, int n) {
  json a = json::array();
  for (int i = 0; i < n; ++i) a.push_back(float_json(v[i]));
  return a;
}

json field_to_json(const core::FieldInfo& f, const FieldValue& v,
                   const std::unordered_map<Entity, int>& file_ids) {
  switch (f.kind) {
    case FieldKind::boolean:
      return std::get<bool>(v);
    case FieldKind::integer:
      return std::get<int64_t>(v);
    case FieldKind::real:
      return float_json(float(std::get<double>(v)));
    case FieldKind::text:
      return std::get<std::string>(v);
    case FieldKind::vec2:
      return vector_json(&std::get<glm::vec2>(v).x, 2);
    case FieldKind::vec3:
      return vector_json(&std::get<glm::vec3>(v).x, 3);
    case FieldKind::vec4:
      return vector_json(&std::get<glm::vec4>(v).x, 4);
    case FieldKind::quat: {
      const glm::quat& q = std::get<glm::quat>(v);
      return json::array({float_json(q.x), float_json(q.y), float_json(q.z),
                          float_json(q.w)});  // x, y, z, w as in glTF
    }
    case FieldKind::entity: {
      auto it = file_ids.find(std::get<Entity>(v));
      return it == file_ids.end() ? json(nullptr) : json(it->second);
    }
    case FieldKind::enumeration:
      return f.enum_names.at(size_t(std::get<int64_t>(v)));
  }
  return nullptr;
}

// Floats of a JSON array of exactly n numbers, or an error message.
std::string read_floats(const json& j, int n, float* out) {
  if (!j.is_array() || int(j.size()) != n)
    return "expected an array of " + std::to_string(n) + " numbers";
  for (int i = 0; i < n; ++i) {
    if (!j[size_t(i)].is_number()) return "expected an array of " + std::to_string(n) + " numbers";
    out[i] = j[size_t(i)].get<float>();
  }
  return {};
}

template <typename V>
std::string read_vector(const json& j, FieldValue& out) {
  V v;
  auto error = read_floats(j, V::length(), &v.x);
  out = v;
  return error;
}

// Parses one field; entity references are returned as file ids in `entity_ref`.
std::string field_from_json(const core::FieldInfo& f, const json& j, FieldValue& out,
                            std::optional<int64_t>& entity_ref) {
  switch (f.kind) {
    case FieldKind::boolean:
      if (!j.is_boolean()) return "expected true or false";
      out = j.get<bool>();
      return {};
    case FieldKind::integer:
      if (!j.is_number_integer()) return "expected an integer";
      out = j.get<int64_t>();
      return {};
    case FieldKind::real:
      if (!j.is_number()) return "expected a number";
      out = j.get<double>();
      return {};
    case FieldKind::text:
      if (!j.is_string()) return "expected a string";
      out = j.get<std::string>();
      return {};
    case FieldKind::vec2:
      return read_vector<glm::vec2>(j, out);
    case FieldKind::vec3:
      return read_vector<glm::vec3>(j, out);
    case FieldKind::vec4:
      return read_vector<glm::vec4>(j, out);
    case FieldKind::quat: {
      float xyzw[4];
      auto e = read_floats(j, 4, xyzw);
      out = glm::quat(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
      return e;
    }
    case FieldKind::entity:
      if (j.is_null()) {
        out = core::null_entity;
        return {};
      }
      if (!j.is_number_integer()) return "expected an entity id or null";
      entity_ref = j.get<int64_t>();
      out = core::null_entity;
      return {};
    case FieldKind::enumeration: {
      if (!j.is_string()) return "expected one of the names of this enumeration";
      for (size_t i = 0; i < f.enum_names.size(); ++i)
        if (f.enum_names[i] == j.get<std::string>()) {
          out = int64_t(i);
          return {};
        }
      std::string names;
      for (const auto& n : f.enum_names) names += (names.empty() ? "" : ", ") + n;
      return "unknown value \"" + j.get<std::string>() + "\" (expected one of " + names + ")";
    }
  }
  return "unsupported field kind";
}

bool has_parent_cycle(core::Registry& registry, Entity start) {
  Entity slow = start, fast = start;
  auto parent = [&](Entity e) {
    const Transform* t = registry.try_get<Transform>(e);
    return t ? t->parent : core::null_entity;
  };
  while (true) {
    fast = parent(fast);
    if (fast.is_null()) return false;
    fast = parent(fast);
    if (fast.is_null()) return false;
    slow = parent(slow);
    if (slow == fast) return true;
  }
}
}  // namespace

std::string scene_to_json(Scene& scene) {
  const auto entities = scene.registry.entities();
  std::unordered_map<Entity, int> file_ids;
  for (size_t i = 0; i < entities.size(); ++i) file_ids[entities[i]] = int(i);
  json doc;
  doc["format"] = "mrscene";
  doc["version"] = scene_file_version;
  json list = json::array();
  for (size_t i = 0; i < entities.size(); ++i) {
    json components = json::object();
    for (const core::ComponentInfo& info : component_types().components()) {
      const void* c = info.try_get(scene.registry, entities[i]);
      if (!c) continue;
      json fields = json::object();
      for (const core::FieldInfo& f : info.fields)
        fields[f.name] = field_to_json(f, f.get(c), file_ids);
      components[info.name] = std::move(fields);
    }
    list.push_back({{"id", int(i)}, {"components", std::move(components)}});
  }
  doc["entities"] = std::move(list);
  return doc.dump(2) + "\n";
}

core::Result<Scene> scene_from_json(const std::string& text, const std::string& source,
                                    const fs::path& folder) {
  json doc = json::parse(text, nullptr, false);
  if (doc.is_discarded()) return make_error(source + ": not valid JSON");
  // (json::value() would throw on a "format" of another type: compared as JSON instead)
  if (!doc.is_object() || !doc.contains("format") || doc["format"] != "mrscene")
    return make_error(source + ": not an .mrscene file (\"format\" must be \"mrscene\")");
  if (!doc.contains("version") || !doc["version"].is_number_integer())
    return make_error(source + ": \"version\" missing or not an integer");
  const int version = doc["version"].get<int>();
  if (version < 1 || version > scene_file_version)
    return make_error(source + ": version " + std::to_string(version) +
                      " is not supported (this build reads up to " +
                      std::to_string(scene_file_version) + ")");
  if (!doc.contains("entities") || !doc["entities"].is_array())
    return make_error(source + ": \"entities\" missing or not an array");

  Scene scene;
  scene.folder = folder;
  const json& list = doc["entities"];
  std::unordered_map<int64_t, Entity> by_file_id;
  for (size_t i = 0; i < list.size(); ++i) {
    const json& e = list[i];
    const std::string where = source + ": entities[" + std::to_string(i) + "]";
    if (!e.is_object() || !e.contains("id") || !e["id"].is_number_integer())
      return make_error(where + ": needs an integer \"id\"");
    const int64_t id = e["id"].get<int64_t>();
    if (by_file_id.count(id)) return make_error(where + ": duplicate id " + std::to_string(id));
    by_file_id[id] = scene.registry.create();
  }
  struct PendingRef {
    Entity entity;
    const core::ComponentInfo* component;
    const core::FieldInfo* field;
    int64_t file_id;
    std::string where;
  };
  std::vector<PendingRef> refs;
  for (size_t i = 0; i < list.size(); ++i) {
    const json& e = list[i];
    const Entity entity = by_file_id[e["id"].get<int64_t>()];
    const std::string where = source + ": entities[" + std::to_string(i) + "]";
    if (!e.contains("components")) continue;
    if (!e["components"].is_object())
      return make_error(where + ": \"components\" must be an object");
    for (const auto& [name, fields] : e["components"].items()) {
      const core::ComponentInfo* info = component_types().find(name);
      if (!info) return make_error(where + ": unknown component \"" + name + "\"");
      if (!fields.is_object()) return make_error(where + "." + name + ": must be an object");
      void* c = info->emplace_default(scene.registry, entity);
      for (const auto& [field_name, value] : fields.items()) {
        const std::string at = where + "." + name + "." + field_name;
        const core::FieldInfo* f = info->field(field_name);
        if (!f) return make_error(at + ": unknown field");
        FieldValue v;
        std::optional<int64_t> ref;
        if (auto err = field_from_json(*f, value, v, ref); !err.empty())
          return make_error(at + ": " + err);
        if (auto err = f->check(v); !err.empty()) return make_error(at + ": " + err);
        f->set(c, v);
        if (ref) refs.push_back({entity, info, f, *ref, at});
      }
    }
  }
  // Resolved after every entity exists; components are looked up again because pools may
  // have moved while later entities were added.
  for (const PendingRef& r : refs) {
    auto it = by_file_id.find(r.file_id);
    if (it == by_file_id.end())
      return make_error(r.where + ": refers to entity id " + std::to_string(r.file_id) +
                        ", which the file does not define");
    r.field->set(r.component->try_get(scene.registry, r.entity), it->second);
  }
  for (Entity entity : scene.registry.entities())
    if (has_parent_cycle(scene.registry, entity))
      return make_error(source + ": Transform.parent links form a cycle");
  return scene;
}

core::Result<FieldValue> parse_field_value(const core::FieldInfo& field,
                                           const std::string& json_text) {
  if (field.kind == FieldKind::entity)
    return make_error(field.name + ": an entity reference, not a value");
  const json j = json::parse(json_text, nullptr, false);
  if (j.is_discarded()) return make_error(field.name + ": '" + json_text + "' is not JSON");
  FieldValue value;
  std::optional<int64_t> unused;
  if (auto error = field_from_json(field, j, value, unused); !error.empty())
    return make_error(field.name + ": " + error);
  if (auto error = field.check(value); !error.empty()) return make_error(field.name + ": " + error);
  return value;
}

core::Status save_scene(const fs::path& path, Scene& scene) {
  return core::write_text_file_atomically(path, scene_to_json(scene));
}

core::Result<Scene> load_scene(const fs::path& path) {
  auto text = core::read_text_file(path);
  if (!text) return text.error();
  return scene_from_json(text.value(), path.string(), path.parent_path());
}

}  // namespace mrfs::scene
