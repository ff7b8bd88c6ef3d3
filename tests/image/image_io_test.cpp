#include <cmath>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <stb_image.h>

#include "engine/image/exr_io.h"
#include "engine/image/image.h"
#include "engine/image/plot.h"
#include "engine/image/png_io.h"
#include "engine/image/samples.h"
#include "tests/support/test_support.h"

namespace mrfs::image {
namespace {

Image gradient(int w, int h, int c) {
  Image img(w, h, c);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < c; ++k)
        img.at(x, y, k) = float(x + 2 * y + 3 * k) / float(w + 2 * h + 3 * c);
  return img;
}

TEST(Png, RoundTripsRawAndSrgb) {
  const auto dir = test::temp_dir();
  const Image img = gradient(17, 9, 4);
  for (auto enc : {PngEncoding::raw, PngEncoding::srgb}) {
    ASSERT_TRUE(write_png(dir / "a.png", img, enc));
    auto back = read_png(dir / "a.png", enc);
    ASSERT_TRUE(back) << back.error().message;
    ASSERT_TRUE(back.value().same_shape(img));
    for (size_t i = 0; i < img.pixels.size(); ++i)
      EXPECT_NEAR(back.value().pixels[i], img.pixels[i],
                  enc == PngEncoding::raw ? 0.5 / 255 : 0.01);
  }
}

// The table gives exactly the formula's codes: on a fine grid of [0, 1], at and beside every
// code's least value (where a table that is off by one would show), and outside [0, 1].
TEST(Srgb, EightBitCodesFromTheTableEqualTheFormula) {
  auto formula = [](float v) { return uint8_t(std::lround(linear_to_srgb(v) * 255.0f)); };
  std::vector<float> values = {-1.0f, -0.0f, 1.0f, 1.5f, std::numeric_limits<float>::infinity()};
  for (int k = 0; k <= (1 << 20); ++k) values.push_back(float(k) / float(1 << 20));
  for (int c = 1; c < 256; ++c) {
    float lo = 0.0f, hi = 1.0f;  // about the least value with code c, by bisection
    for (float mid = 0.5f; mid != lo && mid != hi; mid = 0.5f * (lo + hi))
      (formula(mid) >= c ? hi : lo) = mid;
    float v = hi;
    for (int ulp = 0; ulp < 4; ++ulp) v = std::nextafter(v, 0.0f);
    for (int ulp = 0; ulp < 8; ++ulp, v = std::nextafter(v, 2.0f)) values.push_back(v);
  }
  for (float v : values) ASSERT_EQ(linear_to_srgb8(v), formula(v)) << v;
  EXPECT_EQ(linear_to_srgb8(std::numeric_limits<float>::quiet_NaN()), 0);
}

TEST(Png, SixteenBitDepthMapReadsBack) {
  const auto dir = test::temp_dir();
  Image depth(300, 2, 1);  // wide enough for a stored block boundary per row set
  for (int x = 0; x < 300; ++x) {
    depth.at(x, 0, 0) = 0.001f * float(x);
    depth.at(x, 1, 0) = x == 0 ? std::numeric_limits<float>::infinity()
                               : 70.0f;  // non-finite -> 0, large -> clamped
  }
  ASSERT_TRUE(write_png16(dir / "d.png", depth, 1000.0f));
  int w, h, c;
  stbi_us* data = stbi_load_16((dir / "d.png").c_str(), &w, &h, &c, 1);
  ASSERT_NE(data, nullptr) << stbi_failure_reason();
  EXPECT_EQ(w, 300);
  EXPECT_EQ(h, 2);
  EXPECT_EQ(data[123], 123);
  EXPECT_EQ(data[300], 0);
  EXPECT_EQ(data[301], 65535);
  stbi_image_free(data);
}

// Every code of 8- and 16-bit samples, linear or sRGB, decodes and encodes back to itself;
// out-of-range and NaN values encode to the nearest end.
TEST(Samples, EveryCodeRoundTrips) {
  for (int bits : {8, 16})
    for (Transfer transfer : {Transfer::linear, Transfer::srgb}) {
      const SampleEncoding e{bits, transfer};
      const std::vector<float> table = decode_table(e);
      ASSERT_EQ(table.size(), size_t(1) << bits);
      uint32_t wrong = 0;
      for (uint32_t c = 0; c <= e.max_code(); ++c) wrong += encode_sample(table[c], e) != c;
      EXPECT_EQ(wrong, 0u) << describe(e);
      EXPECT_EQ(table.front(), 0.0f);
      EXPECT_EQ(table.back(), 1.0f);
      EXPECT_EQ(encode_sample(-1.0f, e), 0u);
      EXPECT_EQ(encode_sample(7.0f, e), e.max_code());
      EXPECT_EQ(encode_sample(std::nanf(""), e), 0u);
    }
  EXPECT_EQ(decode_sample(77, {8, Transfer::srgb}), srgb_to_linear(77.0f / 255.0f));
  EXPECT_TRUE(valid({32, Transfer::linear}));
  EXPECT_FALSE(valid({32, Transfer::srgb}));
  EXPECT_FALSE(valid({12, Transfer::linear}));
}

// A 16-bit PNG keeps its 16 bits (stb would reduce it to 8 unless asked).
TEST(Png, SixteenBitStillsKeepTheirBits) {
  const auto dir = test::temp_dir();
  Image grey(40, 2, 1);
  for (int x = 0; x < 40; ++x) grey.at(x, 0, 0) = grey.at(x, 1, 0) = float(1000 * x + 3);
  ASSERT_TRUE(write_png16(dir / "g16.png", grey, 1.0f));
  int bits = 0;
  auto back = read_png(dir / "g16.png", PngEncoding::raw, &bits);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(bits, 16);
  for (int x = 0; x < 40; ++x)
    EXPECT_EQ(back.value().at(x, 0, 0), decode_sample(uint32_t(1000 * x + 3), {16, Transfer::linear}));
  ASSERT_TRUE(write_png(dir / "c8.png", Image(4, 4, 3, 0.5f), PngEncoding::raw));
  ASSERT_TRUE(read_png(dir / "c8.png", PngEncoding::srgb, &bits));
  EXPECT_EQ(bits, 8);
}

TEST(Png, BadFilesAreErrorsNamingTheFile) {
  const auto dir = test::temp_dir();
  std::ofstream(dir / "bad.png") << "not a png";
  auto r = read_png(dir / "bad.png", PngEncoding::raw);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("bad.png"), std::string::npos);
  EXPECT_FALSE(read_png(dir / "missing.png", PngEncoding::raw));
}

TEST(Exr, RoundTripsChannelsAndAttributes) {
  const auto dir = test::temp_dir();
  Image img = gradient(13, 7, 5);
  img.at(2, 3, 4) = std::numeric_limits<float>::infinity();
  const std::vector<std::string> names = {"R", "G", "B", "A", "Z"};
  ASSERT_TRUE(write_exr(dir / "a.exr", img, names, {{"mrfs.note", "hello"}}));
  auto back = read_exr(dir / "a.exr");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back.value().channel_names, names);
  EXPECT_EQ(back.value().attributes.at("mrfs.note"), "hello");
  ASSERT_TRUE(back.value().image.same_shape(img));
  EXPECT_EQ(back.value().image.pixels, img.pixels);
  EXPECT_FALSE(std::filesystem::exists(dir / "a.exr.tmp")) << "no temporary left behind";
}

// Half and unsigned int channels hold integer codes exactly (half to 2048), and say their type.
TEST(Exr, HalfAndUintChannelsHoldIntegerCodesExactly) {
  const auto dir = test::temp_dir();
  Image img(300, 3, 3);
  for (int x = 0; x < img.width; ++x) {
    img.at(x, 0, 0) = float(x % 256);             // 8-bit codes in half
    img.at(x, 1, 0) = float(x % 256) + 1024.0f;  // still exact in half
    for (int y = 0; y < 3; ++y) img.at(x, y, 1) = float(65535 - 217 * x);  // 16-bit in uint
    for (int y = 0; y < 3; ++y) img.at(x, y, 2) = 0.1f * float(x);         // float stays float
  }
  for (int x = 0; x < img.width; ++x) img.at(x, 2, 0) = float(x % 7);
  const std::vector<ExrChannelType> types = {ExrChannelType::half, ExrChannelType::uint32,
                                             ExrChannelType::float32};
  for (ExrCompression compression : {ExrCompression::zip, ExrCompression::piz}) {
    ASSERT_TRUE(write_exr(dir / "codes.exr", img, {}, {}, {types, compression}));
    auto back = read_exr(dir / "codes.exr");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back.value().channel_types, types);
    EXPECT_EQ(back.value().image.pixels, img.pixels);
  }
  EXPECT_FALSE(write_exr(dir / "bad.exr", img, {}, {}, {{ExrChannelType::half}}))
      << "one type per channel";
}

TEST(Exr, FocalStackIsMultiPartWithFocusDistances) {
  const auto dir = test::temp_dir();
  FocalStack stack;
  for (int i = 0; i < 3; ++i) {
    stack.images.push_back(gradient(8, 6, 4));
    stack.images.back().at(0, 0, 0) = float(i);
    stack.focus_D.push_back(0.5 + i);
  }
  ASSERT_TRUE(write_exr_stack(dir / "s.exr", stack));
  auto back = read_exr_stack(dir / "s.exr");
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back.value().size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(back.value().focus_D[size_t(i)], 0.5 + i);
    EXPECT_EQ(back.value().images[size_t(i)].pixels, stack.images[size_t(i)].pixels);
  }
}

TEST(Exr, TruncatedAndGarbageFilesAreErrors) {
  const auto dir = test::temp_dir();
  ASSERT_TRUE(write_exr(dir / "good.exr", gradient(64, 64, 4)));
  std::ifstream in(dir / "good.exr", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (size_t keep : {size_t(0), size_t(8), size_t(200), bytes.size() / 2}) {
    std::ofstream(dir / "cut.exr", std::ios::binary).write(bytes.data(), std::streamsize(keep));
    auto r = read_exr(dir / "cut.exr");
    EXPECT_FALSE(r) << "truncated to " << keep << " bytes";
    if (!r) {
      EXPECT_NE(r.error().message.find("cut.exr"), std::string::npos);
    }
  }
  std::ofstream(dir / "junk.exr") << std::string(1000, 'x');
  EXPECT_FALSE(read_exr(dir / "junk.exr"));
  EXPECT_FALSE(read_exr_stack(dir / "junk.exr"));
}

// What a header claims is allocated before a pixel is read: over the limits it is refused,
// naming the file and the limit.
TEST(Exr, AHeaderClaimingMoreThanTheLimitsIsRefused) {
  const auto dir = test::temp_dir();
  ASSERT_TRUE(write_exr(dir / "big.exr", gradient(64, 64, 4)));
  auto refused = read_exr(dir / "big.exr", ExrLimits{4000, 64});
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("big.exr: 64x64 with 4 channels is over the limit of 4000 pixels"),
            std::string::npos)
      << refused.error().message;
  EXPECT_FALSE(read_exr(dir / "big.exr", ExrLimits{1 << 20, 3}));
  EXPECT_TRUE(read_exr(dir / "big.exr"));  // the defaults hold any rig frame
}

// A header attribute claiming 4 GiB in a file of a few hundred bytes (OpenEXR would allocate it
// before noticing: the fuzzer found a 790-byte file that did) is refused from the header.
TEST(Exr, AnAttributeClaimingMoreThanTheFileHoldsIsRefused) {
  const auto dir = test::temp_dir();
  ASSERT_TRUE(write_exr(dir / "a.exr", gradient(4, 4, 3), {}, {{"mrfs.note", "hello"}}));
  std::ifstream in(dir / "a.exr", std::ios::binary);
  std::string b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string key = std::string("mrfs.note\0string\0", 17);
  const size_t at = b.find(key);
  ASSERT_NE(at, std::string::npos);
  for (int i = 0; i < 4; ++i) b[at + key.size() + size_t(i)] = '\xff';
  std::ofstream(dir / "claims.exr", std::ios::binary) << b;
  for (bool stack : {false, true}) {
    auto single = read_exr(dir / "claims.exr");
    auto parts = read_exr_stack(dir / "claims.exr");
    ASSERT_FALSE(stack ? bool(parts) : bool(single));
    const std::string r = stack ? parts.error().message : single.error().message;
    EXPECT_NE(r.find("claims.exr: header attribute \"mrfs.note\" claims 4294967295 bytes"),
              std::string::npos)
        << r;
  }
  EXPECT_TRUE(read_exr(dir / "a.exr")) << "an intact file still reads";
}

TEST(Image, ResizeCoverKeepsAspectAndCentre) {
  Image src(40, 20, 1);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 40; ++x) src.at(x, y, 0) = float(x);
  const Image out = resize_cover(src, 10, 10);  // scale 2, crop 10 px each side
  EXPECT_NEAR(out.at(0, 5, 0), 10.5f, 1e-4);
  EXPECT_NEAR(out.at(9, 5, 0), 28.5f, 1e-4);
}

}  // namespace
}  // namespace mrfs::image

namespace mrfs::image {
namespace {

TEST(Exr, CorruptedBytesNeverCrash) {
  const auto dir = test::temp_dir();
  ASSERT_TRUE(write_exr(dir / "good.exr", gradient(32, 16, 4), {}, {{"mrfs.k", "v"}}));
  std::ifstream in(dir / "good.exr", std::ios::binary);
  const std::string original((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  uint32_t state = 777;
  auto next = [&] { return state = state * 1664525u + 1013904223u; };
  int refused = 0;
  for (int round = 0; round < 300; ++round) {
    std::string bytes = original;
    const int flips = 1 + int(next() % 6);
    for (int k = 0; k < flips; ++k) bytes[next() % bytes.size()] = char(next() >> 24);
    std::ofstream(dir / "bad.exr", std::ios::binary) << bytes;
    auto r = read_exr(dir / "bad.exr");
    // Either an error that names the file, or an image whose shape and pixels agree (flipped
    // pixel bytes are still an image; flipped header bytes must not give a lying one).
    if (!r) {
      ++refused;
      EXPECT_NE(r.error().message.find("bad.exr"), std::string::npos) << r.error().message;
    } else {
      const Image& img = r.value().image;
      EXPECT_GT(img.width, 0);
      EXPECT_GT(img.height, 0);
      EXPECT_EQ(img.pixels.size(), size_t(img.width) * img.height * img.channels) << round;
    }
  }
  EXPECT_GT(refused, 30) << "of 300 corrupted files, most header damage must be caught";
}

}  // namespace
}  // namespace mrfs::image

namespace mrfs::image {
namespace {

TEST(Image, ToRgbaExpandsGreyAndAddsOpaqueAlpha) {
  Image grey(2, 1, 1, 0.25f), rgb(2, 1, 3, 0.5f), five(2, 1, 5, 0.0f);
  five.at(1, 0, 3) = 0.75f;
  five.at(1, 0, 4) = 9.0f;
  EXPECT_EQ(to_rgba(grey).pixels,
            (std::vector<float>{0.25f, 0.25f, 0.25f, 1, 0.25f, 0.25f, 0.25f, 1}));
  EXPECT_EQ(to_rgba(rgb).pixels, (std::vector<float>{0.5f, 0.5f, 0.5f, 1, 0.5f, 0.5f, 0.5f, 1}));
  EXPECT_EQ(to_rgba(five).at(1, 0, 3), 0.75f)
      << "the fourth channel is alpha; the fifth is dropped";
}

TEST(Image, ResizeCoverRgbIsResizeCoverThenToRgb) {
  Image rgba(9, 5, 4);
  for (size_t i = 0; i < rgba.pixels.size(); ++i) rgba.pixels[i] = float(i % 17) / 16.0f;
  for (auto [w, h] : {std::pair{9, 5}, std::pair{4, 3}, std::pair{16, 7}})
    EXPECT_EQ(resize_cover_rgb(rgba, w, h).pixels, to_rgb(resize_cover(rgba, w, h)).pixels)
        << w << "x" << h << ": at the image's own size it is not resampled, to the same pixels";
}

TEST(Image, WithChannelsKeepsTheFirstChannelsAndPadsWithZero) {
  Image grey_alpha(1, 1, 2), rgba(1, 1, 4);
  grey_alpha.pixels = {0.25f, 0.5f};
  rgba.pixels = {0.1f, 0.2f, 0.3f, 0.4f};
  EXPECT_EQ(with_channels(grey_alpha, 4).pixels, (std::vector<float>{0.25f, 0.25f, 0.25f, 0.5f}));
  EXPECT_EQ(with_channels(grey_alpha, 3).pixels, (std::vector<float>{0.25f, 0.25f, 0.25f}));
  EXPECT_EQ(with_channels(rgba, 3).pixels, (std::vector<float>{0.1f, 0.2f, 0.3f}));
  EXPECT_EQ(with_channels(rgba, 1).pixels, (std::vector<float>{0.1f}));
  EXPECT_EQ(with_channels(Image(1, 1, 1, 2.0f), 2).pixels, (std::vector<float>{2.0f, 0.0f}))
      << "a depth in r of a two-channel GPU format";
}

}  // namespace
}  // namespace mrfs::image

namespace mrfs::image {
namespace {
TEST(Plot, TicksAreRoundAndCoverTheRange) {
  const auto unit = nice_ticks(0, 1, 5);
  ASSERT_EQ(unit.size(), 6u);
  EXPECT_NEAR(unit[3], 0.6, 1e-12);
  const auto t = nice_ticks(21.3, 38.9, 6);  // steps of 2.93 round up to 5
  EXPECT_EQ(t, (std::vector<double>{25, 30, 35}));
}

TEST(Plot, DrawsEachSeriesWhereItsDataLies) {
  PlotSeries red{"red", {0, 10}, {0, 0}, {1, 0, 0}};
  PlotSeries blue{"blue", {0, 10}, {1, 1}, {0, 0, 1}};
  PlotOptions o;
  o.title = "t";
  o.y_min = -0.5;
  o.y_max = 1.5;
  const PlotSeries both[2] = {red, blue};
  const Image img = plot_lines(both, o);
  ASSERT_EQ(img.width, 640);
  // Plot area rows 34..370 map y 1.5..-0.5: y = 0 at row 286, y = 1 at row 118; the middle
  // column is x = 5.
  const int x = 64 + 280;
  EXPECT_FLOAT_EQ(img.at(x, 286, 0), 1.0f);
  EXPECT_FLOAT_EQ(img.at(x, 286, 2), 0.0f);
  EXPECT_FLOAT_EQ(img.at(x, 118, 2), 1.0f);
  EXPECT_FLOAT_EQ(img.at(x, 118, 0), 0.0f);
  EXPECT_FLOAT_EQ(img.at(x, 200, 1), 1.0f);  // background between them
}
}  // namespace
}  // namespace mrfs::image
