#include <gtest/gtest.h>

#include "engine/core/reflection.h"
#include "engine/scene/components.h"

namespace mrfs::core {
namespace {

enum class Mode { fast, exact };
struct Settings {
  int32_t iterations = 8;
  float weight = 0.5f;
  bool enabled = true;
  std::string label = "x";
  glm::vec3 offset{1.0f, 2.0f, 3.0f};
  Mode mode = Mode::exact;
};

TypeRegistry settings_types() {
  TypeRegistry t;
  t.add<Settings>("Settings")
      .field("iterations", &Settings::iterations, "solver iterations", Range{1, 100})
      .field("weight", &Settings::weight, "blend weight", Range{0, 1})
      .field("enabled", &Settings::enabled, "on/off")
      .field("label", &Settings::label, "a name")
      .field("offset", &Settings::offset, "offset, m")
      .enumeration("mode", &Settings::mode, "solver mode", {"fast", "exact"});
  return t;
}

TEST(Reflection, DescribesFieldsWithKindsDefaultsAndRanges) {
  const TypeRegistry t = settings_types();
  const ComponentInfo* info = t.find("Settings");
  ASSERT_NE(info, nullptr);
  ASSERT_EQ(info->fields.size(), 6u);
  const FieldInfo* it = info->field("iterations");
  ASSERT_NE(it, nullptr);
  EXPECT_EQ(it->kind, FieldKind::integer);
  EXPECT_EQ(std::get<int64_t>(it->default_value), 8);
  ASSERT_TRUE(it->range.has_value());
  EXPECT_EQ(it->range->max, 100);
  EXPECT_EQ(info->field("weight")->kind, FieldKind::real);
  EXPECT_EQ(info->field("enabled")->kind, FieldKind::boolean);
  EXPECT_EQ(info->field("label")->kind, FieldKind::text);
  EXPECT_EQ(std::get<glm::vec3>(info->field("offset")->default_value), glm::vec3(1, 2, 3));
  const FieldInfo* mode = info->field("mode");
  EXPECT_EQ(mode->kind, FieldKind::enumeration);
  EXPECT_EQ(mode->enum_names, (std::vector<std::string>{"fast", "exact"}));
  EXPECT_EQ(std::get<int64_t>(mode->default_value), 1);
  EXPECT_EQ(info->field("missing"), nullptr);
}

TEST(Reflection, GetsAndSetsThroughTheRegistry) {
  const TypeRegistry t = settings_types();
  const ComponentInfo* info = t.find("Settings");
  Registry r;
  Entity e = r.create();
  void* c = info->emplace_default(r, e);
  ASSERT_EQ(c, info->try_get(r, e));
  info->field("weight")->set(c, 0.25);
  info->field("mode")->set(c, int64_t(0));
  EXPECT_FLOAT_EQ(r.get<Settings>(e).weight, 0.25f);
  EXPECT_EQ(r.get<Settings>(e).mode, Mode::fast);
  EXPECT_EQ(std::get<double>(info->field("weight")->get(c)), 0.25);
  info->remove(r, e);
  EXPECT_EQ(info->try_get(r, e), nullptr);
}

TEST(Reflection, CheckRejectsWrongTypesRangesAndNonFinite) {
  const TypeRegistry t = settings_types();
  const ComponentInfo* info = t.find("Settings");
  EXPECT_TRUE(info->field("iterations")->check(int64_t(50)).empty());
  EXPECT_FALSE(info->field("iterations")->check(int64_t(0)).empty());
  EXPECT_FALSE(info->field("iterations")->check(2.0).empty()) << "a real is not an int";
  EXPECT_FALSE(info->field("weight")->check(1.5).empty());
  EXPECT_FALSE(info->field("weight")->check(std::nan("")).empty());
  EXPECT_FALSE(info->field("mode")->check(int64_t(2)).empty());
}

TEST(Reflection, SceneComponentsAreAllRegistered) {
  const auto& types = scene::component_types();
  for (const char* name : {"Name", "Transform", "Mesh", "Material", "VirtualContent",
                           "PhantomOccluder", "RigCamera", "DisplayLayout", "CaptureBackground"})
    EXPECT_NE(types.find(name), nullptr) << name;
  const FieldInfo* fov = types.find("RigCamera")->field("fov_y_deg");
  ASSERT_NE(fov, nullptr);
  EXPECT_EQ(std::get<double>(fov->default_value), 30.0);
}

}  // namespace
}  // namespace mrfs::core
