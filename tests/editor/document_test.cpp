// The editor's document model and scripts, without a window: every edit undoes to the same
// file byte for byte, drags merge, autosaves recover, bad input leaves the document alone.
#include <unistd.h>

#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "editor/document/asset_list.h"
#include "editor/document/deploy_job.h"
#include "editor/document/document.h"
#include "editor/document/script.h"
#include "engine/core/file_io.h"
#include "engine/scene/components.h"
#include "engine/scene/scene_file.h"
#include "tests/pipeline/demo_fixture.h"
#include "tests/support/test_support.h"

namespace mrfs::editor {
namespace {
namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  auto t = core::read_text_file(p);
  EXPECT_TRUE(t) << p;
  return t ? t.value() : "";
}

// The demo scene (with its models) copied into a fresh folder.
fs::path demo_copy(const fs::path& dir) {
  test::copy_content(dir, {"demo"});
  return dir / "content/demo/desk.mrscene";
}

TEST(Document, EveryEditUndoesToTheSameTextAndRedoesToItsResult) {
  const fs::path dir = test::temp_dir();
  Document doc;
  ASSERT_TRUE(doc.open(demo_copy(dir)));
  const fs::path model = test::shared_models().front();
  using Edit = std::function<core::Status()>;
  auto ok = [](auto result) { return result ? core::ok_status() : core::Status(result.error()); };
  const std::vector<std::pair<std::string, Edit>> edits = {
      {"add empty", [&] { return ok(doc.add_entity("thing", EntityTemplate::empty)); }},
      {"add rig", [&] { return ok(doc.add_entity("rig2", EntityTemplate::rig_cameras)); }},
      {"add phantom", [&] { return ok(doc.add_entity("hand", EntityTemplate::phantom_box)); }},
      {"add display", [&] { return ok(doc.add_entity("shown", EntityTemplate::display)); }},
      {"set", [&] { return doc.set_field_json(doc.find("hand"), "Transform.translation", "[0, 0.1, -0.4]"); }},
      {"set enum", [&] { return doc.set_field_json(doc.find("shown"), "DisplayLayout.solver", "\"sart\""); }},
      {"set parent", [&] { return doc.set_field_json(doc.find("hand"), "Transform.parent", "\"rig2\""); }},
      {"rename", [&] { return doc.rename(doc.find("thing"), "renamed"); }},
      {"add component", [&] { return doc.add_component(doc.find("renamed"), "VirtualContent"); }},
      {"remove component", [&] { return doc.remove_component(doc.find("hand"), "PhantomOccluder"); }},
      {"reset", [&] { return doc.reset_component(doc.find("hand"), "Transform"); }},
      {"duplicate", [&] { (void)doc.select(doc.find("rig2")); return ok(doc.duplicate_selected()); }},
      {"delete", [&] { (void)doc.select(doc.find("rig")); return doc.delete_selected(); }},
      {"import", [&] { return ok(doc.import_model(model)); }},
  };
  // text() is kept between changes: it must never be stale, and the revision (what the
  // viewport watches) must move on every change.
  auto fresh = [&] { return scene::scene_to_json(doc.scene()); };
  for (const auto& [what, apply] : edits) {
    const std::string before = doc.text();
    uint64_t revision = doc.revision();
    ASSERT_TRUE(apply()) << what;
    const std::string after = doc.text();
    EXPECT_NE(after, before) << what;
    EXPECT_EQ(after, fresh()) << what;
    EXPECT_NE(doc.revision(), revision) << what;
    revision = doc.revision();
    ASSERT_TRUE(doc.undo()) << what;
    EXPECT_EQ(doc.text(), before) << what;
    EXPECT_EQ(doc.text(), fresh()) << what;
    EXPECT_NE(doc.revision(), revision) << what;
    revision = doc.revision();
    ASSERT_TRUE(doc.redo()) << what;
    EXPECT_EQ(doc.text(), after) << what;
    EXPECT_NE(doc.revision(), revision) << what;
  }
  EXPECT_EQ(doc.history().size(), edits.size());
  EXPECT_TRUE(doc.dirty());
  // All the way back is the file as opened.
  while (doc.can_undo()) ASSERT_TRUE(doc.undo());
  EXPECT_FALSE(doc.dirty());
}

TEST(Document, SaveAfterUndoIsTheFileBeforeTheEditByteForByte) {
  const fs::path dir = test::temp_dir();
  Document doc;
  ASSERT_TRUE(doc.open(demo_copy(dir)));
  ASSERT_TRUE(doc.save(dir / "before.mrscene"));
  ASSERT_TRUE(doc.select(doc.find("rig")));
  ASSERT_TRUE(doc.delete_selected());  // the rig and both cameras under it
  EXPECT_TRUE(doc.find("left camera").is_null());
  ASSERT_TRUE(doc.undo());
  ASSERT_TRUE(doc.save(dir / "after.mrscene"));
  EXPECT_EQ(read(dir / "after.mrscene"), read(dir / "before.mrscene"));
  // The children came back under their parent.
  const core::Entity cam = doc.find("left camera");
  ASSERT_FALSE(cam.is_null());
  EXPECT_EQ(doc.scene().registry.get<scene::Transform>(cam).parent, doc.find("rig"));
}

TEST(Document, ASliderDragIsOneStep) {
  Document doc;
  auto box = doc.add_entity("box", EntityTemplate::mesh);
  ASSERT_TRUE(box);
  const std::string before = doc.text();
  for (int i = 1; i <= 20; ++i)
    ASSERT_TRUE(doc.set_field(box.value(), "Transform", "translation",
                              glm::vec3(0.01f * i, 0, 0), "drag 1"));
  EXPECT_EQ(doc.history().size(), 2u);  // the add, and the drag
  EXPECT_FLOAT_EQ(doc.scene().registry.get<scene::Transform>(doc.find("box")).translation.x, 0.2f);
  ASSERT_TRUE(doc.undo());
  EXPECT_EQ(doc.text(), before);
  // A second drag of the same field after an undo is a step of its own.
  ASSERT_TRUE(doc.set_field(doc.find("box"), "Transform", "translation", glm::vec3(1, 0, 0), "drag 2"));
  EXPECT_EQ(doc.history().size(), 2u);
  EXPECT_FALSE(doc.can_redo());
}

// A save that cannot be written (here: its temporary file's name is taken by a folder) keeps
// the old file byte for byte and the edits in the document, still unsaved.
TEST(Document, AFailedSaveKeepsTheOldFileAndTheEdits) {
  const fs::path dir = test::temp_dir();
  const fs::path file = demo_copy(dir);
  Document doc;
  ASSERT_TRUE(doc.open(file));
  const std::string on_disk = read(file);
  ASSERT_TRUE(doc.add_entity("new work", EntityTemplate::phantom_box));
  fs::path blocker = file;
  blocker += ".tmp-" + std::to_string(::getpid());
  fs::create_directories(blocker / "inside");
  auto saved = doc.save();
  ASSERT_FALSE(saved);
  EXPECT_NE(saved.error().message.find(blocker.filename().string()), std::string::npos) << saved.error().message;
  EXPECT_EQ(read(file), on_disk);
  EXPECT_TRUE(doc.dirty());
  EXPECT_FALSE(doc.find("new work").is_null());
  fs::remove_all(blocker);
  ASSERT_TRUE(doc.save());
  EXPECT_FALSE(doc.dirty());
  Document again;
  ASSERT_TRUE(again.open(file));
  EXPECT_FALSE(again.find("new work").is_null());
}

TEST(Document, BadEditsAndAMalformedSceneLeaveTheDocumentAsItWas) {
  const fs::path dir = test::temp_dir();
  Document doc;
  ASSERT_TRUE(doc.open(demo_copy(dir)));
  ASSERT_TRUE(doc.add_entity("mine", EntityTemplate::empty));
  const std::string text = doc.text();
  const size_t steps = doc.history().size();
  std::ofstream(dir / "bad.mrscene") << "{\"format\": \"mrscene\", \"version\": 1, \"entities\": [{\"id\": 0, "
                                        "\"components\": {\"Transform\": {\"scale\": 3}}}]}";
  auto opened = doc.open(dir / "bad.mrscene");
  ASSERT_FALSE(opened);
  EXPECT_NE(opened.error().message.find("bad.mrscene"), std::string::npos) << opened.error().message;
  const core::Entity mine = doc.find("mine");
  EXPECT_FALSE(doc.set_field_json(mine, "Transform.scale", "[1, 2]"));
  EXPECT_FALSE(doc.set_field_json(mine, "DisplayLayout.panels", "3"));  // no such component on it
  EXPECT_FALSE(doc.set_field_json(mine, "Nonsense.x", "1"));
  EXPECT_FALSE(doc.set_field_json(doc.find("display"), "DisplayLayout.panels", "99"));  // range
  EXPECT_FALSE(doc.add_component(mine, "Transform"));  // already there
  EXPECT_FALSE(doc.reparent(doc.find("rig"), doc.find("left camera")));  // a cycle
  EXPECT_FALSE(doc.import_model(dir / "missing.gltf"));
  EXPECT_FALSE(doc.save(dir / "no/such/folder/x.mrscene"));
  EXPECT_EQ(doc.text(), text);
  EXPECT_EQ(doc.history().size(), steps);
  EXPECT_EQ(doc.path(), dir / "content/demo/desk.mrscene");
}

TEST(Document, SavingElsewhereKeepsAssetsReachable) {
  const fs::path dir = test::temp_dir();
  Document doc;
  ASSERT_TRUE(doc.open(demo_copy(dir)));
  fs::create_directories(dir / "elsewhere/deeper");
  ASSERT_TRUE(doc.save(dir / "elsewhere/deeper/desk.mrscene"));
  auto moved = scene::load_scene(dir / "elsewhere/deeper/desk.mrscene");
  ASSERT_TRUE(moved) << moved.error().message;
  int checked = 0;
  scene::for_each_relative_path(moved.value(), [&](std::string& p) {
    EXPECT_TRUE(fs::exists(moved.value().resolve(p)) || p.find("captures") != std::string::npos) << p;
    ++checked;
  });
  EXPECT_GT(checked, 0);
}

TEST(Document, AutosaveEvery30SecondsAndRecoveryAfterACrash) {
  const fs::path dir = test::temp_dir();
  const fs::path file = demo_copy(dir);
  const auto t0 = std::chrono::steady_clock::now();
  std::string unsaved, as_opened;
  {
    Document doc;
    ASSERT_TRUE(doc.open(file));
    as_opened = doc.text();
    auto clean = doc.autosave_if_due(t0);
    ASSERT_TRUE(clean);
    EXPECT_FALSE(clean.value());  // nothing to keep
    ASSERT_TRUE(doc.add_entity("unsaved work", EntityTemplate::phantom_plane));
    EXPECT_TRUE(doc.autosave_if_due(t0).value());
    ASSERT_TRUE(doc.rename(doc.find("unsaved work"), "more unsaved work"));
    EXPECT_FALSE(doc.autosave_if_due(t0 + std::chrono::seconds(10)).value());
    EXPECT_TRUE(doc.autosave_if_due(t0 + std::chrono::seconds(31)).value());
    unsaved = doc.text();
  }  // the editor dies here without saving
  auto found = Document::recoverable_autosave(file);
  ASSERT_TRUE(found);
  Document again;
  ASSERT_TRUE(again.recover(file));
  EXPECT_EQ(again.text(), unsaved);
  EXPECT_TRUE(again.dirty());
  ASSERT_TRUE(again.undo());  // back to the file as it was saved
  EXPECT_EQ(again.text(), as_opened);
  ASSERT_TRUE(again.redo());
  ASSERT_TRUE(again.save());
  EXPECT_FALSE(fs::exists(again.autosave_path()));
  EXPECT_FALSE(Document::recoverable_autosave(file));
  EXPECT_EQ(read(file), unsaved);
}

// The asset browser's listing: models, images, captures (not their frames) and scenes, by
// kind then path; path fields are stored relative to the scene, as its file writes them.
TEST(Assets, TheBrowserListsEachKindAndPathFieldsAreStoredRelativeToTheScene) {
  const fs::path dir = test::temp_dir();
  fs::create_directories(dir / "assets/models/cube");
  fs::create_directories(dir / "content/captures/desk");
  fs::create_directories(dir / "content/scenes");
  for (const char* f : {"assets/models/cube/cube.gltf", "assets/models/b.glb", "assets/models/cube/Skin.PNG",
                        "assets/readme.txt", "content/captures/desk/capture.json",
                        "content/captures/desk/frame_0000.png", "content/scenes/desk.mrscene"})
    std::ofstream(dir / f) << "x";
  const auto listed = list_assets({dir / "assets", dir / "content", dir / "missing"});
  std::vector<std::pair<AssetFile, std::string>> got;
  for (const AssetEntry& a : listed) got.push_back({a.kind, a.path.lexically_relative(dir).generic_string()});
  const std::vector<std::pair<AssetFile, std::string>> want = {
      {AssetFile::model, "assets/models/b.glb"},
      {AssetFile::model, "assets/models/cube/cube.gltf"},
      {AssetFile::image, "assets/models/cube/Skin.PNG"},
      {AssetFile::capture, "content/captures/desk"},
      {AssetFile::scene, "content/scenes/desk.mrscene"}};
  EXPECT_EQ(got, want);
  // The reflected path fields say what they name, so the inspector can offer a picker.
  EXPECT_EQ(scene::component_types().find("Mesh")->field("asset")->asset, core::AssetKind::model);
  EXPECT_EQ(scene::component_types().find("Material")->field("base_color_texture")->asset,
            core::AssetKind::image);
  EXPECT_EQ(scene::component_types().find("CaptureBackground")->field("capture")->asset,
            core::AssetKind::capture);
  EXPECT_EQ(scene::component_types().find("Name")->field("value")->asset, core::AssetKind::none);

  Document doc(dir / "content/scenes");
  auto e = doc.add_entity("bg", EntityTemplate::capture_background);
  ASSERT_TRUE(e);
  ASSERT_TRUE(doc.set_path_field(e.value(), "CaptureBackground", "capture", dir / "content/captures/desk"));
  EXPECT_EQ(doc.scene().registry.get<scene::CaptureBackground>(e.value()).capture, "../captures/desk");
}

// The editor's deploy runs beside the UI: its progress moves, it ends with the verified
// release (or the error), and the headset folder then holds it as current.
TEST(DeployJob, RunsOnItsOwnThreadAndEndsWithTheVerifiedReleaseOrTheError) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  auto wait = [](const DeployJob& job) {
    for (int i = 0; i < 1200 && !job.result(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return job.result();
  };
  DeployJob good(scene, (dir / "headset").string());
  EXPECT_EQ(good.target(), (dir / "headset").string());
  const auto done = wait(good);
  ASSERT_TRUE(done) << "the deploy did not end within 60 s";
  ASSERT_TRUE(done.value()) << done.value().error().message;
  EXPECT_EQ(good.progress().done, 1.0);
  EXPECT_EQ(fs::read_symlink(dir / "headset/current"), done.value().value().release);

  std::ofstream(dir / "not_a_folder") << "x";  // the target is a file
  DeployJob bad(scene, (dir / "not_a_folder").string());
  const auto failed = wait(bad);
  ASSERT_TRUE(failed);
  EXPECT_FALSE(failed.value());
  EXPECT_LT(bad.progress().done, 1.0);
}

TEST(EditorScript, RunsCommandsAndNamesTheLineThatFailed) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  std::ofstream(dir / "edit.txt") << "# place a phantom over the capture\n"
                                     "open " << scene.string() << "\n"
                                     "\n"
                                     "add-entity \"left hand\" phantom-box\n"
                                     "set Transform.translation [0.02, -0.03, -0.35]\n"
                                     "set Transform.scale [0.08, 0.02, 0.1]\n"
                                     "duplicate\n"
                                     "rename \"right hand\"\n"
                                     "parent rig\n"
                                     "undo\n"
                                     "save\n"
                                     "bundle " << (dir / "bundle").string() << "\n"
                                     "deploy " << (dir / "headset").string() << "\n"
                                     "quit\n"
                                     "this line is never read\n";
  Document doc;
  ScriptRunner runner(doc, nullptr);
  std::vector<std::string> log;
  runner.set_log([&](const std::string& l) { log.push_back(l); });
  auto ran = runner.run_file(dir / "edit.txt");
  ASSERT_TRUE(ran) << ran.error().message;
  EXPECT_TRUE(runner.quit_requested());
  auto saved = scene::load_scene(scene);
  ASSERT_TRUE(saved);
  Document check;
  ASSERT_TRUE(check.open(scene));
  ASSERT_FALSE(check.find("right hand").is_null());
  EXPECT_EQ(check.scene().registry.get<scene::Transform>(check.find("right hand")).parent,
            core::null_entity);  // the parent step was undone
  EXPECT_FLOAT_EQ(check.scene().registry.get<scene::Transform>(check.find("left hand")).scale.y, 0.02f);
  EXPECT_TRUE(fs::is_symlink(dir / "headset/current"));
  // saved, bundled, the deploy's steps (one line each: bundling, checking, copying,
  // verifying, switching, deployed), then its verified result.
  ASSERT_EQ(log.size(), 9u) << testing::PrintToString(log);
  EXPECT_NE(log[4].find("deploy 40%: copying"), std::string::npos) << log[4];
  EXPECT_NE(log[8].find("verified"), std::string::npos);

  std::ofstream(dir / "bad.txt") << "open " << scene.string() << "\nselect rig\nset Transform.scale [1]\n";
  auto bad = ScriptRunner(doc, nullptr).run_file(dir / "bad.txt");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("bad.txt:3: set: "), std::string::npos) << bad.error().message;
  for (const char* line : {"focus 1.5", "view headset", "screenshot x.png", "capture-seek 3"}) {
    auto s = ScriptRunner(doc, nullptr).run_line(line);
    ASSERT_FALSE(s) << line;
    EXPECT_NE(s.error().message.find("viewport"), std::string::npos) << s.error().message;
  }
  EXPECT_FALSE(ScriptRunner(doc, nullptr).run_line("fly-to-the-moon"));
  EXPECT_FALSE(ScriptRunner(doc, nullptr).run_line("add-entity x no-such-template"));
  ASSERT_TRUE(ScriptRunner(doc, nullptr).run_line("add-entity unsaved"));
  auto refused = ScriptRunner(doc, nullptr).run_line("bundle " + (dir / "b2").string());
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("unsaved"), std::string::npos);
}

TEST(EditorScript, TheHeadlessEditorRunsAScriptAndExitsNonZeroNamingTheFailedLine) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = demo_copy(dir);
  std::ofstream(dir / "ok.txt") << "add-entity shelf phantom-plane\nset Transform.translation [0, -0.1, -0.5]\nsave\n";
  std::string out;
  const std::string editor = MRFS_EDITOR_BINARY;
  ASSERT_EQ(test::run_command(editor + " " + scene.string() + " --script " + (dir / "ok.txt").string() +
                                  " --headless", out), 0) << out;
  Document check;
  ASSERT_TRUE(check.open(scene));
  EXPECT_FALSE(check.find("shelf").is_null());
  std::ofstream(dir / "bad.txt") << "# fine\nselect shelf\nadd-component Nothing\n";
  EXPECT_NE(test::run_command(editor + " " + scene.string() + " --script " + (dir / "bad.txt").string() +
                                  " --headless", out), 0);
  EXPECT_NE(out.find("bad.txt:3: add-component: no component 'Nothing'"), std::string::npos) << out;
  // Without --headless it needs a screen, and says so when there is none.
  EXPECT_NE(test::run_command("env -u DISPLAY " + editor + " --script " + (dir / "ok.txt").string(), out), 0);
  EXPECT_NE(out.find("DISPLAY"), std::string::npos) << out;
}

TEST(EditorScript, SplitsQuotedWordsAndKeepsSetValuesWhole) {
  EXPECT_EQ(split_command("  select \"left camera\" "), (std::vector<std::string>{"select", "left camera"}));
  EXPECT_EQ(split_command("set Name.value \"a b\""),
            (std::vector<std::string>{"set", "Name.value", "\"a b\""}));
  EXPECT_EQ(split_command("set Transform.translation [0, 1, 2]\r"),
            (std::vector<std::string>{"set", "Transform.translation", "[0, 1, 2]"}));
  EXPECT_TRUE(split_command("   ").empty());
}

}  // namespace
}  // namespace mrfs::editor
