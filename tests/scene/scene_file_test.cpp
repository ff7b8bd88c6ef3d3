#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/scene/scene_file.h"
#include "tests/support/test_support.h"

namespace mrfs::scene {
namespace {

Scene sample_scene() {
  Scene s;
  auto& r = s.registry;
  const core::Entity root = r.create();
  r.emplace<Name>(root, "root");
  r.emplace<Transform>(root, core::null_entity, glm::vec3(0.1f, -2.5f, 3.0f),
                       glm::normalize(glm::quat(0.9f, 0.1f, 0.3f, -0.2f)), glm::vec3(1, 2, 0.5f));
  const core::Entity child = r.create();
  r.emplace<Name>(child, "child \"quoted\" ünïcode");
  r.emplace<Transform>(child, root, glm::vec3(1.0f / 3.0f), glm::quat(1, 0, 0, 0), glm::vec3(1));
  r.emplace<Mesh>(child, "models/thing.glb", 3);
  r.emplace<Material>(child, glm::vec4(0.2f, 0.4f, 0.6f, 0.5f), "tex.png", AlphaMode::blend, 0.25f);
  r.emplace<VirtualContent>(child, false);
  const core::Entity phantom = r.create();
  r.emplace<PhantomOccluder>(phantom);
  r.emplace<Mesh>(phantom, "builtin:box", 0);
  const core::Entity cam = r.create();
  r.emplace<RigCamera>(cam, Eye::right, 42.5f, 640, 360, 2.0f, 0.1f, 50.0f);
  r.emplace<DisplayLayout>(cam);
  r.emplace<CaptureBackground>(cam, "../captures/x", 4);
  return s;
}

// Every field of every component, given a value of the wrong JSON type, is an error that
// names the file, the entity and Component.field (no json exception reaches the caller).
TEST(SceneFile, AWrongTypeInAnyFieldNamesIt) {
  Scene s;
  const core::Entity e = s.registry.create();
  for (const core::ComponentInfo& info : component_types().components()) info.emplace_default(s.registry, e);
  const nlohmann::json good = nlohmann::json::parse(scene_to_json(s));
  int fields = 0;
  for (const core::ComponentInfo& info : component_types().components())
    for (const core::FieldInfo& f : info.fields) {
      nlohmann::json doc = good;
      nlohmann::json& v = doc["entities"][0]["components"][info.name][f.name];
      v = v.is_string() ? nlohmann::json(5) : nlohmann::json("five");
      auto r = scene_from_json(doc.dump(), "w.mrscene", ".");
      ASSERT_FALSE(r) << info.name << "." << f.name;
      EXPECT_NE(r.error().message.find("w.mrscene: entities[0]." + info.name + "." + f.name + ":"),
                std::string::npos)
          << r.error().message;
      ++fields;
    }
  EXPECT_GE(fields, 50);
}

TEST(SceneFile, SaveLoadRoundTripsExactly) {
  const auto dir = test::temp_dir();
  Scene s = sample_scene();
  ASSERT_TRUE(save_scene(dir / "a.mrscene", s));
  auto loaded = load_scene(dir / "a.mrscene");
  ASSERT_TRUE(loaded) << loaded.error().message;
  Scene& l = loaded.value();
  EXPECT_EQ(scene_to_json(l), scene_to_json(s));
  // Field by field, through the typed components.
  const auto es = l.registry.entities();
  ASSERT_EQ(es.size(), 4u);
  const auto& t = l.registry.get<Transform>(es[0]);
  const auto& t0 = s.registry.get<Transform>(s.registry.entities()[0]);
  EXPECT_EQ(t.translation, t0.translation);
  EXPECT_EQ(t.rotation, t0.rotation);
  EXPECT_EQ(t.scale, t0.scale);
  EXPECT_EQ(l.registry.get<Transform>(es[1]).parent, es[0]);
  EXPECT_EQ(l.registry.get<Transform>(es[1]).translation, glm::vec3(1.0f / 3.0f));
  EXPECT_EQ(l.registry.get<Name>(es[1]).value, "child \"quoted\" ünïcode");
  EXPECT_EQ(l.registry.get<Material>(es[1]).alpha_mode, AlphaMode::blend);
  EXPECT_EQ(l.registry.get<Mesh>(es[1]).node, 3);
  EXPECT_FALSE(l.registry.get<VirtualContent>(es[1]).visible);
  EXPECT_TRUE(l.registry.has<PhantomOccluder>(es[2]));
  EXPECT_EQ(l.registry.get<RigCamera>(es[3]).eye, Eye::right);
  EXPECT_FLOAT_EQ(l.registry.get<RigCamera>(es[3]).fov_y_deg, 42.5f);
  EXPECT_EQ(l.registry.get<CaptureBackground>(es[3]).frame, 4);
  // And a second save is byte-identical to the first.
  ASSERT_TRUE(save_scene(dir / "b.mrscene", l));
  EXPECT_EQ(core::read_text_file(dir / "a.mrscene").value(),
            core::read_text_file(dir / "b.mrscene").value());
}

TEST(SceneFile, HandWrittenSceneWithDefaults) {
  auto s = scene_from_json(R"({"format": "mrscene", "version": 1, "entities": [
      {"id": 7, "components": {"Name": {"value": "cam"}, "RigCamera": {"eye": "left"}}},
      {"id": 3, "components": {"Transform": {"parent": 7, "translation": [0, 1, 2]}}}]})",
                           "hand.mrscene", ".");
  ASSERT_TRUE(s) << s.error().message;
  const auto es = s.value().registry.entities();
  ASSERT_EQ(es.size(), 2u);
  EXPECT_EQ(s.value().registry.get<RigCamera>(es[0]).width_px, 1024);
  EXPECT_EQ(s.value().registry.get<Transform>(es[1]).parent, es[0]);
  EXPECT_EQ(s.value().registry.get<Transform>(es[1]).scale, glm::vec3(1.0f));
}

struct BadScene {
  const char* text;
  const char* expected;  // part of the error message
};

class SceneFileErrors : public ::testing::TestWithParam<BadScene> {};

TEST_P(SceneFileErrors, AreRefusedWithWhereAndWhat) {
  auto s = scene_from_json(GetParam().text, "bad.mrscene", ".");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("bad.mrscene"), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find(GetParam().expected), std::string::npos) << s.error().message;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, SceneFileErrors,
    ::testing::Values(
        BadScene{"{not json", "not valid JSON"},
        BadScene{R"({"format": "other", "version": 1, "entities": []})", "format"},
        BadScene{R"({"format": "mrscene", "version": 99, "entities": []})", "version 99"},
        BadScene{R"({"format": "mrscene", "version": 1})", "entities"},
        BadScene{
            R"({"format": "mrscene", "version": 1, "entities": [{"id": 0, "components": {"Bogus": {}}}]})",
            "unknown component \"Bogus\""},
        BadScene{
            R"({"format": "mrscene", "version": 1, "entities": [{"id": 0, "components": {"Name": {"nme": "x"}}}]})",
            "Name.nme: unknown field"},
        BadScene{
            R"({"format": "mrscene", "version": 1, "entities": [{"id": 0, "components": {"Name": {"value": 5}}}]})",
            "Name.value: expected a string"},
        BadScene{
            R"({"format": "mrscene", "version": 1, "entities": [{"id": 0, "components": {"RigCamera": {"fov_y_deg": 500}}}]})",
            "RigCamera.fov_y_deg: value"},
        BadScene{
            R"({"format": "mrscene", "version": 1, "entities": [{"id": 0, "components": {"RigCamera": {"eye": "middle"}}}]})",
            "unknown value \"middle\""},
        BadScene{
            R"({"format": "mrscene", "version": 1, "entities": [{"id": 0, "components": {"Transform": {"translation": [1, 2]}}}]})",
            "Transform.translation: expected an array of 3"},
        BadScene{
            R"({"format": "mrscene", "version": 1, "entities": [{"id": 0, "components": {"Transform": {"parent": 9}}}]})",
            "entity id 9"},
        BadScene{R"({"format": "mrscene", "version": 1, "entities": [{"id": 0}, {"id": 0}]})",
                 "duplicate id"},
        BadScene{R"({"format": 5, "version": 1, "entities": []})",  // a wrong type, no throw
                 "\"format\" must be \"mrscene\""},
        BadScene{R"({"format": "mrscene", "version": 1, "entities": [
                   {"id": 0, "components": {"Transform": {"parent": 1}}},
                   {"id": 1, "components": {"Transform": {"parent": 0}}}]})",
                 "cycle"}));

TEST(SceneFile, MissingFileIsAnError) {
  auto s = load_scene(test::temp_dir() / "nope.mrscene");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("nope.mrscene"), std::string::npos);
}

TEST(SceneFile, DemoSceneLoads) {
  auto s = load_scene(test::source_dir() / "content/demo/desk.mrscene");
  ASSERT_TRUE(s) << s.error().message;
  int phantoms = 0, cameras = 0;
  s.value().registry.view<PhantomOccluder>().each(
      [&](core::Entity, PhantomOccluder&) { ++phantoms; });
  s.value().registry.view<RigCamera>().each([&](core::Entity, RigCamera&) { ++cameras; });
  EXPECT_GE(phantoms, 1);
  EXPECT_EQ(cameras, 2);
}

}  // namespace
}  // namespace mrfs::scene
