// Hostile files of a few hundred bytes that claim gigabytes: each is refused by its cap with an
// error that says so, before anything is allocated. The verbs run under an address-space limit
// (prlimit --as), so an allocation of gigabytes would end them with an internal error or a
// crash instead of the expected message.
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>

#include "engine/core/file_io.h"
#include "engine/image/exr_io.h"
#include "runtime/rig/capture_folder.h"
#include "tests/support/test_support.h"

namespace mrfs {
namespace {
namespace fs = std::filesystem;

// 2 GiB; not under AddressSanitizer, which reserves terabytes of address space for its shadow
// memory (and reports any allocation of gigabytes itself).
#if defined(__SANITIZE_ADDRESS__)
constexpr const char* address_space_limit = "";
#else
constexpr const char* address_space_limit = "prlimit --as=2147483648 ";
#endif

// Runs `mrfs <arguments>` under the address-space limit; its exit code, output in `log`.
int run_limited(const std::string& arguments, std::string& log) {
  return test::run_command(std::string(address_space_limit) + test::binary_path().string() + " " +
                               arguments,
                           log);
}

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// The header of a baseline JPEG claiming `width` x `height` pixels, three components, and no
// image data: stb would allocate the full planes on reading the frame header.
std::string jpeg_header(uint16_t width, uint16_t height) {
  std::string b = "\xFF\xD8";                       // start of image
  b += std::string("\xFF\xC0\x00\x11\x08", 5);      // SOF0, length 17, 8-bit samples
  b += char(height >> 8), b += char(height & 0xff);
  b += char(width >> 8), b += char(width & 0xff);
  b += char(3);
  for (char id = 1; id <= 3; ++id) b += id, b += char(0x11), b += char(0);
  b += "\xFF\xD9";  // end of image
  return b;
}

TEST(ResourceCaps, AJpegTextureClaimingGigabytesIsRefusedBeforeDecoding) {
  const fs::path dir = test::temp_dir();
  write_bytes(dir / "huge.jpg", jpeg_header(60000, 60000));  // 10.8 GB of RGB if decoded
  ASSERT_LT(fs::file_size(dir / "huge.jpg"), 100u);
  write_bytes(dir / "model.gltf", R"({"asset": {"version": "2.0"}, "images": [{"uri": "huge.jpg"}]})");
  std::string log;
  EXPECT_EQ(run_limited("scene import " + (dir / "model.gltf").string() + " --into " +
                            (dir / "s.mrscene").string(),
                        log),
            1)
      << log;
  EXPECT_NE(log.find("images[0]: 60000x60000 pixels, over the limit of 67108864"), std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(dir / "s.mrscene")) << "nothing written for a refused model";
}

TEST(ResourceCaps, AModelFileOverTheSizeLimitIsNotRead) {
  const fs::path dir = test::temp_dir();
  // A sparse 2 GiB buffer file: nothing on disk, but reading it would take 2 GiB.
  {
    std::ofstream big(dir / "big.bin", std::ios::binary);
    big.seekp((std::streamoff(2) << 30) - 1);
    big.put('\0');
  }
  write_bytes(dir / "model.gltf", R"({"asset": {"version": "2.0"},
    "buffers": [{"uri": "big.bin", "byteLength": 2147483648}]})");
  std::string log;
  EXPECT_EQ(run_limited("scene import " + (dir / "model.gltf").string() + " --into " +
                            (dir / "s.mrscene").string(),
                        log),
            1)
      << log;
  EXPECT_NE(log.find("big.bin: 2147483648 bytes, over the limit of 1073741824 bytes"),
            std::string::npos)
      << log;
}

// An EXR stack whose header claims 60000x60000 pixels (40 GiB of RGB floats, and an offset
// table and line buffers OpenEXR would allocate on opening it): a real 16x16 file of a few
// hundred bytes with its data window patched.
TEST(ResourceCaps, AnExrHeaderClaimingGigabytesIsRefusedBeforeReading) {
  const fs::path dir = test::temp_dir();
  image::FocalStack stack;
  stack.images.push_back(image::Image(16, 16, 3, 0.5f));
  stack.focus_D.push_back(1.0);
  ASSERT_TRUE(image::write_exr_stack(dir / "huge.exr", stack));
  auto bytes = core::read_text_file(dir / "huge.exr");
  ASSERT_TRUE(bytes);
  std::string b = bytes.value();
  const std::string key = std::string("dataWindow\0box2i\0", 17);
  const size_t at = b.find(key);
  ASSERT_NE(at, std::string::npos);
  const int32_t window[4] = {0, 0, 59999, 59999};
  std::memcpy(b.data() + at + key.size() + 4, window, sizeof window);  // after the size field
  write_bytes(dir / "huge.exr", b);
  std::string log;
  EXPECT_EQ(run_limited("display " + (dir / "huge.exr").string() + " --vergence 1 --frames 1 --out " +
                            (dir / "out").string(),
                        log),
            1)
      << log;
  EXPECT_NE(log.find("huge.exr"), std::string::npos) << log;
  EXPECT_NE(log.find("60000x60000 with 3 channels is over the limit"), std::string::npos) << log;
}

// capture.json claiming 65536x65536 frames over files of 16x8: refused at the first frame,
// naming the file, without allocating what the metadata claims.
TEST(ResourceCaps, ACaptureClaimingMorePixelsThanItsFilesHoldIsRefused) {
  const fs::path dir = test::temp_dir();
  rig::Capture c;
  c.folder = dir / "cap";
  fs::create_directories(c.folder);
  c.samples = {8, image::Transfer::linear};
  for (int i = 0; i < 3; ++i) {
    rig::CaptureFrame f;
    f.file = "frame_" + std::to_string(i) + ".exr";
    f.sequence = uint64_t(i);
    f.focus_D = 1.0 + i;
    f.timestamp_ns = i * 1000;
    f.exposure_ms = 10;
    ASSERT_TRUE(rig::write_capture_frame(c, f, image::Image(16, 8, 3, 0.5f), {}, {}));
    c.frames.push_back(f);
  }
  c.width = 65536;
  c.height = 65536;
  ASSERT_TRUE(rig::write_capture_metadata(c));
  std::string log;
  EXPECT_EQ(run_limited("display " + c.folder.string() + " --vergence 1 --frames 1 --out " +
                            (dir / "out").string(),
                        log),
            1)
      << log;
  EXPECT_NE(log.find("frame_0.exr: size 16x8 differs from capture.json's"), std::string::npos)
      << log;
}

}  // namespace
}  // namespace mrfs
