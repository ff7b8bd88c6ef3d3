#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/scene/gltf_loader.h"
#include "engine/scene/scene_file.h"
#include "tests/support/test_support.h"

namespace mrfs::scene {
namespace {
namespace fs = std::filesystem;

class SharedModel : public ::testing::TestWithParam<fs::path> {};

TEST_P(SharedModel, LoadsWithValidGeometry) {
  auto m = load_gltf(GetParam());
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_FALSE(m.value().meshes.empty());
  ASSERT_FALSE(m.value().roots.empty());
  for (const MeshData& mesh : m.value().meshes)
    for (const Primitive& p : mesh.primitives) {
      EXPECT_FALSE(p.vertices.empty());
      EXPECT_FALSE(p.indices.empty());
      const size_t per = p.topology == Topology::triangles ? 3
                         : p.topology == Topology::lines   ? 2
                                                           : 1;
      EXPECT_EQ(p.indices.size() % per, 0u);
      for (uint32_t i : p.indices) ASSERT_LT(i, p.vertices.size());
    }
}

INSTANTIATE_TEST_SUITE_P(Data, SharedModel, ::testing::ValuesIn(test::shared_models()),
                         [](const auto& info) { return test::model_test_name(info.param); });

TEST(Gltf, EverySharedModelIsCovered) {
  EXPECT_GE(test::shared_models().size(), 20u)
      << "expected the shared glTF data under " << test::shared_data_dir()
      << " (configure with -DMRFS_SHARED_DATA_DIR=...)";
}

// Index counts after lowering, computed from the file's own JSON for every primitive mode.
TEST(Gltf, PrimitiveModesAreLoweredToLists) {
  std::set<int> modes_seen;
  for (int i = 0; i < 16; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "Mesh_PrimitiveMode_%02d.gltf", i);
    const fs::path path = test::shared_data_dir() /
                          "gltf/gltf-sdk-resources/glTF-Asset-Generator/Mesh_PrimitiveMode" / name;
    const auto doc = nlohmann::json::parse(core::read_text_file(path).value());
    auto m = load_gltf(path);
    ASSERT_TRUE(m) << m.error().message;
    const auto& prim = doc["meshes"][0]["primitives"][0];
    const int mode = prim.value("mode", 4);
    modes_seen.insert(mode);
    const size_t n =
        prim.contains("indices")
            ? doc["accessors"][prim["indices"].get<int>()]["count"].get<size_t>()
            : doc["accessors"][prim["attributes"]["POSITION"].get<int>()]["count"].get<size_t>();
    size_t expected = 0;
    switch (mode) {
      case 0:
        expected = n;
        break;
      case 1:
        expected = n - n % 2;
        break;
      case 2:
        expected = 2 * n;
        break;
      case 3:
        expected = 2 * (n - 1);
        break;
      case 4:
        expected = n - n % 3;
        break;
      case 5:
      case 6:
        expected = 3 * (n - 2);
        break;
    }
    const Primitive& p = m.value().meshes[0].primitives[0];
    EXPECT_EQ(p.indices.size(), expected) << name << " mode " << mode;
    const Topology want = mode == 0   ? Topology::points
                          : mode <= 3 ? Topology::lines
                                      : Topology::triangles;
    EXPECT_EQ(p.topology, want) << name;
  }
  EXPECT_EQ(modes_seen.size(), 7u) << "the data set covers all seven modes";
}

TEST(Gltf, SparseAccessorSubstitutesValues) {
  auto m =
      load_gltf(test::shared_data_dir() / "gltf/gltf-sdk-resources/gltf/SimpleSparseAccessor.gltf");
  ASSERT_TRUE(m) << m.error().message;
  const auto& v = m.value().meshes[0].primitives[0].vertices;
  ASSERT_EQ(v.size(), 14u);
  EXPECT_EQ(v[8].position, glm::vec3(1, 2, 0));
  EXPECT_EQ(v[10].position, glm::vec3(3, 3, 0));
  EXPECT_EQ(v[12].position, glm::vec3(5, 4, 0));
  EXPECT_EQ(v[9].position, glm::vec3(2, 1, 0)) << "untouched by the sparse values";
}

TEST(Gltf, InterleavedBufferAndMatrixNodes) {
  auto m = load_gltf(test::shared_data_dir() / "gltf/gltf-sdk-resources/glb/BoxInterleaved.glb");
  ASSERT_TRUE(m) << m.error().message;
  const auto& p = m.value().meshes[0].primitives[0];
  EXPECT_EQ(p.vertices.size(), 24u);
  for (const Vertex& v : p.vertices) EXPECT_NEAR(glm::length(v.normal), 1.0f, 1e-5f);
  EXPECT_NEAR(p.material.base_color.r, 0.8f, 1e-6f);
  // Node 0 has a matrix: a -90 deg rotation about X, decomposed to TRS.
  const glm::quat q = m.value().nodes[0].rotation;
  EXPECT_NEAR(std::abs(q.w), std::sqrt(0.5f), 1e-5f);
  EXPECT_NEAR(std::abs(q.x), std::sqrt(0.5f), 1e-5f);
}

TEST(Gltf, TexturedCubeHasItsBaseColourTexture) {
  auto m = load_gltf(test::shared_data_dir() / "gltf/tinygltf-models/Cube/Cube.gltf");
  ASSERT_TRUE(m) << m.error().message;
  const auto& p = m.value().meshes[0].primitives[0];
  ASSERT_GE(p.material.texture, 0);
  const Texture& t = m.value().textures[size_t(p.material.texture)];
  EXPECT_GT(t.width, 0);
  EXPECT_EQ(t.rgba.size(), size_t(t.width) * t.height * 4);
}

TEST(Gltf, ImportBuildsTheNodeHierarchyAndRoundTrips) {
  const auto dir = test::temp_dir();
  auto m = load_gltf(test::shared_data_dir() / "gltf/gltf-sdk-resources/glb/BoxInterleaved.glb");
  ASSERT_TRUE(m);
  Scene s;
  s.folder = dir;
  auto root = import_gltf(s, m.value(), "BoxInterleaved.glb", "box");
  ASSERT_TRUE(root);
  EXPECT_EQ(s.registry.alive_count(), 3u);  // root + 2 nodes
  int meshes = 0;
  s.registry.view<Mesh, Transform>().each([&](core::Entity, Mesh& mesh, Transform& t) {
    ++meshes;
    EXPECT_EQ(mesh.node, 1);
    EXPECT_FALSE(t.parent.is_null());
    EXPECT_NE(t.parent, root.value()) << "mesh node hangs below the matrix node";
  });
  EXPECT_EQ(meshes, 1);
  ASSERT_TRUE(save_scene(dir / "s.mrscene", s));
  auto back = load_scene(dir / "s.mrscene");
  ASSERT_TRUE(back);
  EXPECT_EQ(scene_to_json(back.value()), scene_to_json(s));
}

// ---- malformed files ----------------------------------------------------------------------

void write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

// A one-triangle glTF whose buffer is a data URI; `indices` are three uint16 values.
std::string triangle_gltf(const std::string& buffer_uri, int byte_length,
                          const std::string& extra_accessor = "") {
  return R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "buffers": [{"uri": ")" +
         buffer_uri + R"(", "byteLength": )" + std::to_string(byte_length) + R"(}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": )" +
         (extra_accessor.empty() ? "3" : extra_accessor) + R"(, "type": "VEC3"},
                  {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]})";
}

std::string triangle_bytes(uint16_t third_index) {
  std::string b(44, '\0');
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::memcpy(b.data(), pos, 36);
  const uint16_t idx[3] = {0, 1, third_index};
  std::memcpy(b.data() + 36, idx, 6);
  return b;
}

void expect_refused(const fs::path& p, const std::string& needle) {
  auto m = load_gltf(p);
  ASSERT_FALSE(m) << p << " loaded but should not";
  EXPECT_NE(m.error().message.find(p.filename().string()), std::string::npos) << m.error().message;
  EXPECT_NE(m.error().message.find(needle), std::string::npos) << m.error().message;
}

TEST(GltfMalformed, ValidTriangleLoads) {
  const auto dir = test::temp_dir();
  write(dir / "tri.bin", triangle_bytes(2));
  write(dir / "tri.gltf", triangle_gltf("tri.bin", 44));
  auto m = load_gltf(dir / "tri.gltf");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m.value().meshes[0].primitives[0].indices, (std::vector<uint32_t>{0, 1, 2}));
}

// Signed indices (the fuzzer's -16640 became an undefined conversion) are refused by type.
TEST(GltfMalformed, SignedIndicesAreRefused) {
  const auto dir = test::temp_dir();
  write(dir / "tri.bin", triangle_bytes(0xbf00));  // -16640 as a signed short
  std::string text = triangle_gltf("tri.bin", 44);
  text.replace(text.rfind("5123"), 4, "5122");  // SHORT
  write(dir / "tri.gltf", text);
  expect_refused(dir / "tri.gltf", "indices must be unsigned integer scalars");
}

TEST(GltfMalformed, OutOfRangeVertexIndex) {
  const auto dir = test::temp_dir();
  write(dir / "tri.bin", triangle_bytes(7));
  write(dir / "tri.gltf", triangle_gltf("tri.bin", 44));
  expect_refused(dir / "tri.gltf", "indices[2]: vertex index 7 out of range");
}

TEST(GltfMalformed, AccessorBeyondItsBufferView) {
  const auto dir = test::temp_dir();
  write(dir / "tri.bin", triangle_bytes(2));
  write(dir / "tri.gltf", triangle_gltf("tri.bin", 44, "1000"));
  expect_refused(dir / "tri.gltf", "accessors[0]");
}

TEST(GltfMalformed, MissingBuffer) {
  const auto dir = test::temp_dir();
  write(dir / "tri.gltf", triangle_gltf("missing.bin", 44));
  expect_refused(dir / "tri.gltf", "missing.bin");
}

TEST(GltfMalformed, UriOutsideTheModelFolderIsNotRead) {
  const auto dir = test::temp_dir();
  fs::create_directories(dir / "model");
  write(dir / "secret.bin", triangle_bytes(2));  // exists, but outside the model's folder
  write(dir / "model" / "tri.gltf", triangle_gltf("../secret.bin", 44));
  expect_refused(dir / "model" / "tri.gltf", "secret.bin is outside the model's folder");
  write(dir / "model" / "abs.gltf", triangle_gltf((dir / "secret.bin").string(), 44));
  expect_refused(dir / "model" / "abs.gltf", "secret.bin");  // tinygltf finds no such relative file
}

TEST(GltfMalformed, MissingImage) {
  const auto dir = test::temp_dir();
  const fs::path cube = test::shared_data_dir() / "gltf/tinygltf-models/Cube";
  fs::copy_file(cube / "Cube.gltf", dir / "Cube.gltf");
  fs::copy_file(cube / "Cube.bin", dir / "Cube.bin");  // the PNG textures are left out
  expect_refused(dir / "Cube.gltf", "Cube_BaseColor.png");
}

TEST(GltfMalformed, InvalidJsonAndTruncatedGlb) {
  const auto dir = test::temp_dir();
  write(dir / "bad.gltf", R"({"asset": {"version": "2.0"}, "meshes": [)");
  expect_refused(dir / "bad.gltf", "");
  std::ifstream in(test::shared_data_dir() / "gltf/gltf-sdk-resources/glb/BoxInterleaved.glb",
                   std::ios::binary);
  const std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (size_t keep : {size_t(0), size_t(11), size_t(20), size_t(100), glb.size() - 40}) {
    write(dir / "cut.glb", glb.substr(0, keep));
    expect_refused(dir / "cut.glb", "");
  }
}

TEST(GltfMalformed, BadNodeReferences) {
  const auto dir = test::temp_dir();
  write(dir / "tri.bin", triangle_bytes(2));
  std::string text = triangle_gltf("tri.bin", 44);
  auto doc = nlohmann::json::parse(text);
  doc["nodes"] = nlohmann::json::parse(R"([{"mesh": 0, "children": [5]}])");
  write(dir / "child.gltf", doc.dump());
  expect_refused(dir / "child.gltf", "children");
  doc["nodes"] = nlohmann::json::parse(R"([{"children": [1]}, {"children": [0]}])");
  write(dir / "cycle.gltf", doc.dump());
  auto m = load_gltf(dir / "cycle.gltf");
  EXPECT_FALSE(m);
  doc["nodes"] = nlohmann::json::parse(R"([{"mesh": 4}])");
  write(dir / "mesh.gltf", doc.dump());
  expect_refused(dir / "mesh.gltf", "mesh");
}

}  // namespace
}  // namespace mrfs::scene

namespace mrfs::scene {
namespace {

// Random byte corruption of a valid GLB and glTF: every variant must load or be refused, never
// crash or hang (a crash fails the whole test binary).
TEST(GltfMalformed, CorruptedBytesNeverCrash) {
  const auto dir = test::temp_dir();
  for (const char* source : {"gltf/gltf-sdk-resources/glb/BoxInterleaved.glb",
                             "gltf/gltf-sdk-resources/gltf/SimpleSparseAccessor.gltf"}) {
    std::ifstream in(test::shared_data_dir() / source, std::ios::binary);
    const std::string original((std::istreambuf_iterator<char>(in)),
                               std::istreambuf_iterator<char>());
    const fs::path target = dir / fs::path(source).filename();
    uint32_t state = 12345;
    auto next = [&] { return state = state * 1664525u + 1013904223u; };
    int refused = 0;
    for (int round = 0; round < 300; ++round) {
      std::string bytes = original;
      const int flips = 1 + int(next() % 8);
      for (int k = 0; k < flips; ++k) bytes[next() % bytes.size()] = char(next() >> 24);
      std::ofstream(target, std::ios::binary) << bytes;
      auto m = load_gltf(target);
      if (!m) {
        ++refused;
        EXPECT_NE(m.error().message.find(target.filename().string()), std::string::npos);
      }
    }
    EXPECT_GT(refused, 0) << source;
  }
}

}  // namespace
}  // namespace mrfs::scene
