#include "tests/support/test_support.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "engine/image/png_io.h"

namespace mrfs::test {
namespace fs = std::filesystem;

fs::path source_dir() {
  return MRFS_SOURCE_DIR;
}
fs::path shared_data_dir() {
  return MRFS_SHARED_DATA_DIR;
}
fs::path binary_path() {
  return MRFS_BINARY;
}

fs::path temp_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name)
    if (c == '/') c = '_';
  const fs::path dir = fs::path(MRFS_TEST_OUTPUT_DIR) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

gpu::Context& gpu_context() {
  static std::unique_ptr<gpu::Context> ctx = [] {
    gpu::ContextOptions options;
    options.validation = true;  // always on in tests
    auto c = gpu::Context::create(options);
    if (!c) {
      std::fprintf(stderr, "GPU context: %s\n", c.error().message.c_str());
      std::abort();
    }
    return std::move(c.value());
  }();
  return *ctx;
}

namespace {
pid_t xvfb_pid = 0;
void stop_xvfb() {
  if (xvfb_pid > 0) {
    kill(xvfb_pid, SIGTERM);
    waitpid(xvfb_pid, nullptr, 0);
  }
}
}  // namespace

std::string ensure_x_screen() {
  if (const char* d = std::getenv("DISPLAY"); d && *d) return d;
  // Xvfb writes its display number to the pipe once it accepts connections (-displayfd).
  int ready[2];
  if (pipe(ready) != 0) std::abort();
  xvfb_pid = fork();
  if (xvfb_pid == 0) {
    close(ready[0]);
    const std::string fd = std::to_string(ready[1]);
    execlp("Xvfb", "Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "1280x1024x24", "-nolisten",
           "tcp", static_cast<char*>(nullptr));
    _exit(127);
  }
  close(ready[1]);
  std::string number;
  char c;
  while (read(ready[0], &c, 1) == 1 && c != '\n') number += c;
  close(ready[0]);
  if (number.empty()) {
    std::fprintf(stderr, "Xvfb did not start (Debian package xvfb)\n");
    std::abort();
  }
  std::atexit(stop_xvfb);
  const std::string display = ":" + number;
  setenv("DISPLAY", display.c_str(), 1);
  return display;
}

void expect_no_validation_errors() {
  auto& ctx = gpu_context();
  EXPECT_TRUE(ctx.validation_enabled());
  EXPECT_EQ(ctx.validation_error_count(), 0u);
  for (const auto& m : ctx.validation_messages()) ADD_FAILURE() << "validation: " << m;
}

void expect_matches_golden(const image::Image& actual, const std::string& name) {
  const fs::path golden = source_dir() / "tests" / "golden" / (name + ".png");
  if (const char* update = std::getenv("MRFS_UPDATE_GOLDEN");
      update && std::string(update) == "1") {
    ASSERT_TRUE(image::write_png(golden, actual, image::PngEncoding::raw));
    return;
  }
  auto expected = image::read_png(golden, image::PngEncoding::raw);
  ASSERT_TRUE(expected) << expected.error().message << " (run with MRFS_UPDATE_GOLDEN=1 to create)";
  ASSERT_EQ(expected.value().width, actual.width);
  ASSERT_EQ(expected.value().height, actual.height);
  ASSERT_EQ(expected.value().channels, actual.channels);
  image::Image diff(actual.width, actual.height, actual.channels, 0.0f);
  size_t within = 0;
  double total = 0;
  for (size_t i = 0; i < actual.pixels.size(); ++i) {
    // Quantise the actual values as the PNG would store them.
    const float a = std::round(std::clamp(actual.pixels[i], 0.0f, 1.0f) * 255.0f) / 255.0f;
    const float d = std::abs(a - expected.value().pixels[i]);
    diff.pixels[i] = std::min(1.0f, d * 10.0f);
    within += d <= 2.0f / 255.0f + 1e-6f ? 1 : 0;
    total += d;
  }
  if (diff.channels == 4)
    for (size_t i = 3; i < diff.pixels.size(); i += 4) diff.pixels[i] = 1.0f;
  const double fraction = double(within) / double(actual.pixels.size());
  const double mean = total / double(actual.pixels.size());
  EXPECT_GE(fraction, 0.995) << name << ": values within 2/255";
  EXPECT_LT(mean, 0.5 / 255.0) << name << ": mean absolute difference";
  if (fraction < 0.995 || mean >= 0.5 / 255.0) {
    const fs::path out = fs::path(MRFS_TEST_OUTPUT_DIR) / "golden";
    fs::create_directories(out);
    (void)image::write_png(out / (name + ".actual.png"), actual, image::PngEncoding::raw);
    (void)image::write_png(out / (name + ".diff.png"), diff, image::PngEncoding::raw);
    ADD_FAILURE() << "wrote " << (out / (name + ".actual.png")) << " and the diff image";
  }
}

std::vector<fs::path> shared_models() {
  std::vector<fs::path> out;
  // Missing data must not break test discovery; Gltf.EverySharedModelIsCovered reports it.
  std::error_code ec;
  if (!fs::is_directory(shared_data_dir() / "gltf", ec)) return out;
  for (const auto& e : fs::recursive_directory_iterator(shared_data_dir() / "gltf"))
    if (e.path().extension() == ".gltf" || e.path().extension() == ".glb") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::string model_test_name(const fs::path& model) {
  std::string n = model.stem().string();
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
}

int run_command(const std::string& command, std::string& output) {
  output.clear();
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) output.append(buf.data(), n);
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace mrfs::test
