#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/image/png_io.h"
#include "runtime/rig/capture_folder.h"
#include "tests/support/test_support.h"

namespace mrfs::rig {
namespace {
namespace fs = std::filesystem;

// Three small stills of a sweep, 8-bit sRGB, named so that sorting gives the capture order.
fs::path make_stills(const fs::path& dir) {
  fs::create_directories(dir / "stills");
  for (int i = 0; i < 3; ++i) {
    image::Image img(16, 8, 3, 0.1f * float(i + 1));
    EXPECT_TRUE(image::write_png(dir / "stills" / ("shot" + std::to_string(i) + ".png"), img,
                                 image::PngEncoding::raw));
  }
  return dir / "stills";
}

TEST(Capture, ImportsStillsWithEvenlySpacedFocusAndReadsThemBack) {
  const auto dir = test::temp_dir();
  auto c = import_stills(make_stills(dir), dir / "cap", {4.0, 1.0, 30.0, 10.0});
  ASSERT_TRUE(c) << c.error().message;
  auto loaded = load_capture(dir / "cap");
  ASSERT_TRUE(loaded) << loaded.error().message;
  const Capture& cap = loaded.value();
  ASSERT_EQ(cap.frames.size(), 3u);
  EXPECT_EQ(cap.width, 16);
  EXPECT_EQ(cap.height, 8);
  EXPECT_DOUBLE_EQ(cap.frames[0].focus_D, 4.0);
  EXPECT_DOUBLE_EQ(cap.frames[1].focus_D, 2.5);
  EXPECT_DOUBLE_EQ(cap.frames[2].focus_D, 1.0);
  EXPECT_EQ(cap.frames[1].timestamp_ns, 33333333);
  EXPECT_DOUBLE_EQ(cap.frames[2].exposure_ms, 10.0);
  auto frame = read_capture_frame(cap, 2);
  ASSERT_TRUE(frame) << frame.error().message;
  // sRGB 0.3 (77/255) decoded to linear light, exactly as the still decodes.
  EXPECT_EQ(frame.value().at(5, 5, 0), image::srgb_to_linear(77.0f / 255.0f));
  EXPECT_FLOAT_EQ(frame.value().at(5, 5, 3), 1.0f);
}

// Stills keep their bit depth (8-bit colour, 16-bit grey here) and read back as exactly the
// floats the still decodes to; grey is replicated to RGB.
TEST(Capture, ImportedStillsKeepTheirBitDepthExactly) {
  const auto dir = test::temp_dir();
  for (int bits : {8, 16}) {
    const fs::path stills = dir / ("stills" + std::to_string(bits));
    fs::create_directories(stills);
    for (int i = 0; i < 2; ++i) {
      image::Image img(20, 6, bits == 8 ? 3 : 1);
      for (size_t k = 0; k < img.pixels.size(); ++k)
        img.pixels[k] = bits == 8 ? float((k * 37 + size_t(i)) % 256) / 255.0f
                                  : float((k * 2711 + size_t(i)) % 65536);
      const fs::path path = stills / ("s" + std::to_string(i) + ".png");
      ASSERT_TRUE(bits == 8 ? image::write_png(path, img, image::PngEncoding::raw)
                            : image::write_png16(path, img, 1.0f));
    }
    const fs::path out = dir / ("cap" + std::to_string(bits));
    ASSERT_TRUE(import_stills(stills, out, {2.0, 1.0, 30.0, 10.0}));
    auto c = load_capture(out);
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(c.value().samples, (image::SampleEncoding{bits, image::Transfer::srgb}));
    for (int i = 0; i < 2; ++i) {
      auto still = image::read_png(stills / ("s" + std::to_string(i) + ".png"),
                                   image::PngEncoding::srgb);
      auto frame = read_capture_frame(c.value(), size_t(i));
      ASSERT_TRUE(still && frame) << (frame ? "" : frame.error().message);
      EXPECT_EQ(image::to_rgb(frame.value()).pixels, image::to_rgb(still.value()).pixels)
          << bits << "-bit still " << i;
    }
  }
}

TEST(Capture, NaturalOrderComparesNumbersAsNumbers) {
  EXPECT_TRUE(natural_less("image2.png", "image10.png"));
  EXPECT_FALSE(natural_less("image10.png", "image2.png"));
  EXPECT_TRUE(natural_less("image9.png", "image10.png"));
  EXPECT_TRUE(natural_less("a1b2", "a1b10"));
  EXPECT_TRUE(natural_less("img1.png", "img01.png") != natural_less("img01.png", "img1.png"));
  EXPECT_TRUE(natural_less("frame", "frame1"));
  EXPECT_FALSE(natural_less("x", "x"));
}

// A camera's unpadded numbering (image1 ... image12) comes in as numbered, not as image1,
// image10, image11, image12, image2; each frame names its still; name and list orders too.
TEST(Capture, ImportsAnUnpaddedSweepInNaturalOrderNameOrderOrAsListed) {
  const auto dir = test::temp_dir();
  fs::create_directories(dir / "stills");
  for (int i = 1; i <= 12; ++i)
    ASSERT_TRUE(image::write_png(dir / "stills" / ("image" + std::to_string(i) + ".png"),
                                 image::Image(4, 2, 3, float(i) / 20.0f), image::PngEncoding::raw));
  auto natural = import_stills(dir / "stills", dir / "natural", {4.0, 0.5, 30.0, 10.0});
  ASSERT_TRUE(natural) << natural.error().message;
  auto loaded = load_capture(dir / "natural");
  ASSERT_TRUE(loaded) << loaded.error().message;
  for (int i = 0; i < 12; ++i) {
    EXPECT_EQ(loaded.value().frames[size_t(i)].source_file, "image" + std::to_string(i + 1) + ".png");
    auto frame = read_capture_frame(loaded.value(), size_t(i));
    ASSERT_TRUE(frame);
    EXPECT_NEAR(frame.value().at(0, 0, 0), image::srgb_to_linear(std::round(255.0f * float(i + 1) / 20.0f) / 255.0f), 1e-4);
  }
  ImportOptions by_name{4.0, 0.5, 30.0, 10.0, ImportOrder::name, {}};
  auto named = import_stills(dir / "stills", dir / "named", by_name);
  ASSERT_TRUE(named);
  EXPECT_EQ(named.value().frames[1].source_file, "image10.png");
  std::ofstream(dir / "order.txt") << "# far to near\nimage12.png\n\nimage3.png\r\nimage1.png\n";
  ImportOptions listed{4.0, 0.5, 30.0, 10.0, ImportOrder::list, dir / "order.txt"};
  auto as_listed = import_stills(dir / "stills", dir / "listed", listed);
  ASSERT_TRUE(as_listed) << as_listed.error().message;
  ASSERT_EQ(as_listed.value().frames.size(), 3u);
  EXPECT_EQ(as_listed.value().frames[0].source_file, "image12.png");
  EXPECT_EQ(as_listed.value().frames[2].source_file, "image1.png");
  std::ofstream(dir / "bad.txt") << "image1.png\nimage99.png\n";
  ImportOptions bad{4.0, 0.5, 30.0, 10.0, ImportOrder::list, dir / "bad.txt"};
  auto refused = import_stills(dir / "stills", dir / "bad", bad);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("bad.txt:2: no image image99.png"), std::string::npos)
      << refused.error().message;
  std::ofstream(dir / "twice.txt") << "image1.png\nimage1.png\n";
  ImportOptions twice{4.0, 0.5, 30.0, 10.0, ImportOrder::list, dir / "twice.txt"};
  EXPECT_FALSE(import_stills(dir / "stills", dir / "twice", twice));
}

TEST(Capture, AFormatOfTheWrongTypeIsAnErrorNamingTheFile) {
  const auto dir = test::temp_dir();
  fs::create_directories(dir / "cap");
  std::ofstream(dir / "cap/capture.json") << R"({"format": 5, "version": 1})";
  auto c = load_capture(dir / "cap");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("capture.json: \"format\" must be"), std::string::npos)
      << c.error().message;
}

TEST(Capture, KeyboardSweepImports) {
  const auto dir = test::temp_dir();
  auto c = import_stills(test::shared_data_dir() / "focalstack-keyboard", dir / "kb",
                         {4.0, 0.5, 30.0, 10.0});
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c.value().frames.size(), 15u);
  EXPECT_EQ(c.value().width, 1024);
  EXPECT_EQ(c.value().height, 576);
  ASSERT_TRUE(load_capture(dir / "kb"));
}

TEST(Capture, FailedImportKeepsThePreviousCapture) {
  const auto dir = test::temp_dir();
  const fs::path stills = make_stills(dir);
  ASSERT_TRUE(import_stills(stills, dir / "cap", {2.0, 1.0, 30.0, 10.0}));
  image::Image odd(5, 5, 3, 0.5f);  // a different size: the import must fail
  ASSERT_TRUE(image::write_png(stills / "shot9.png", odd, image::PngEncoding::raw));
  auto again = import_stills(stills, dir / "cap", {2.0, 1.0, 30.0, 10.0});
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("shot9.png"), std::string::npos);
  auto kept = load_capture(dir / "cap");
  ASSERT_TRUE(kept) << kept.error().message;
  EXPECT_EQ(kept.value().frames.size(), 3u);
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".import-"), std::string::npos)
        << "staging left behind";
}

struct BadMeta {
  const char* json;
  const char* expected;
};
class CaptureMetadataErrors : public ::testing::TestWithParam<BadMeta> {};

TEST_P(CaptureMetadataErrors, NameTheFieldAndFile) {
  const auto dir = test::temp_dir();
  ASSERT_TRUE(import_stills(make_stills(dir), dir / "cap", {2.0, 1.0, 30.0, 10.0}));
  ASSERT_TRUE(core::write_text_file_atomically(dir / "cap" / "capture.json", GetParam().json));
  auto c = load_capture(dir / "cap");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("capture.json"), std::string::npos) << c.error().message;
  EXPECT_NE(c.error().message.find(GetParam().expected), std::string::npos) << c.error().message;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CaptureMetadataErrors,
    ::testing::Values(
        BadMeta{"[1, 2", "not valid JSON"},
        BadMeta{
            R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": []})",
            "frames"},
        BadMeta{
            R"({"format": "mrfs.capture", "version": 1, "width": -3, "height": 8, "frames": []})",
            "width"},
        BadMeta{R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": [
                  {"file": "../../etc/passwd", "sequence": 0, "focus_D": 1, "timestamp_ns": 0, "exposure_ms": 10}]})",
                "frames[0].file"},
        BadMeta{R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": [
                  {"file": "frame_0000.exr", "sequence": 0, "timestamp_ns": 0, "exposure_ms": 10}]})",
                "frames[0].focus_D"},
        BadMeta{R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": [
                  {"file": "nothere.exr", "sequence": 0, "focus_D": 1, "timestamp_ns": 0, "exposure_ms": 10}]})",
                "does not exist"},
        BadMeta{R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": [
                  {"file": "frame_0000.exr", "sequence": 0, "focus_D": 1, "timestamp_ns": 50, "exposure_ms": 10},
                  {"file": "frame_0001.exr", "sequence": 1, "focus_D": 1, "timestamp_ns": 10, "exposure_ms": 10}]})",
                "frames[1].timestamp_ns"},
        // Numbers no integer holds, and a name longer than the file system allows: errors
        // that name the field, not undefined conversions or a filesystem_error thrown.
        BadMeta{R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": [
                  {"file": "frame_0000.exr", "sequence": 0, "focus_D": 1, "timestamp_ns": 1e300, "exposure_ms": 10}]})",
                "frames[0].timestamp_ns"},
        BadMeta{R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": [
                  {"file": "frame_0000.exr", "sequence": 1e300, "focus_D": 1, "timestamp_ns": 0, "exposure_ms": 10}]})",
                "frames[0].sequence"},
        BadMeta{R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": [
                  {"file": "frame_0000.exr", "sequence": 0, "focus_D": 1, "timestamp_ns": 0, "exposure_ms": 10}],
                  "ground_truth": [{"file": "gt.exr", "first_frame": 0, "timestamp_ns": 1e300}]})",
                "ground_truth[0]"},
        BadMeta{R"({"format": "mrfs.capture", "version": 1, "width": 16, "height": 8, "frames": [
                  {"file": "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa.exr", "sequence": 0, "focus_D": 1, "timestamp_ns": 0, "exposure_ms": 10}]})",
                "does not exist"}));

// Every field of capture.json, and of a frame in it, given a value of the wrong JSON type, is
// an error that names the file and the field.
TEST(Capture, AWrongTypeInAnyFieldNamesIt) {
  const auto dir = test::temp_dir();
  ASSERT_TRUE(import_stills(make_stills(dir), dir / "cap", {2.0, 1.0, 30.0, 10.0}));
  const auto good = nlohmann::json::parse(core::read_text_file(dir / "cap/capture.json").value());
  auto wrong_type = [](const nlohmann::json& v) {
    return v.is_string() || v.is_array() || v.is_object() ? nlohmann::json(5) : nlohmann::json("five");
  };
  int fields = 0;
  auto expect_named = [&](const nlohmann::json& doc, const std::string& field) {
    ASSERT_TRUE(core::write_text_file_atomically(dir / "cap/capture.json", doc.dump()));
    auto c = load_capture(dir / "cap");
    ASSERT_FALSE(c) << field;
    EXPECT_NE(c.error().message.find("capture.json"), std::string::npos) << c.error().message;
    EXPECT_NE(c.error().message.find(field), std::string::npos) << field << ": " << c.error().message;
    ++fields;
  };
  for (const auto& [key, value] : good.items()) {
    if (key == "lens_schedule" || key == "source_info") continue;  // kept as the recorder wrote them
    auto doc = good;
    doc[key] = wrong_type(value);
    expect_named(doc, key);
  }
  for (const auto& [key, value] : good["frames"][0].items()) {
    auto doc = good;
    doc["frames"][0][key] = wrong_type(value);
    expect_named(doc, "frames[0]." + key);
  }
  EXPECT_GE(fields, 10);
}

TEST(Capture, FrameOfTheWrongSizeIsAnError) {
  const auto dir = test::temp_dir();
  ASSERT_TRUE(import_stills(make_stills(dir), dir / "cap", {2.0, 1.0, 30.0, 10.0}));
  auto text = core::read_text_file(dir / "cap" / "capture.json").value();
  text.replace(text.find("\"width\": 16"), 11, "\"width\": 32");
  ASSERT_TRUE(core::write_text_file_atomically(dir / "cap" / "capture.json", text));
  auto c = load_capture(dir / "cap");
  ASSERT_TRUE(c);
  auto f = read_capture_frame(c.value(), 0);
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("frame_0000.exr"), std::string::npos);
}

}  // namespace
}  // namespace mrfs::rig
