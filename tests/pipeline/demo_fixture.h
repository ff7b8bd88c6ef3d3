// The demo scene copied into a test folder (<dir>/content/demo, its models in <dir>/assets), over
// a small synthetic recording where the scene looks for its capture
// (<dir>/content/captures/keyboard): 6 frames (two stacks of 3 focus distances) at 48x28,
// filmed from content/synthetic/moving_desk.
#pragma once

#include <filesystem>
#include <initializer_list>

#include <gtest/gtest.h>

#include "runtime/pipeline/record.h"
#include "tests/support/test_support.h"

namespace mrfs::test {

// The repository's content layout under `dir`: content/<folder> for each folder named, and
// assets/ (the models those scenes use, at ../../assets from them).
inline void copy_content(const std::filesystem::path& dir, std::initializer_list<const char*> folders) {
  namespace fs = std::filesystem;
  for (const char* folder : folders) {
    fs::create_directories(dir / "content" / folder);
    fs::copy(source_dir() / "content" / folder, dir / "content" / folder, fs::copy_options::recursive);
  }
  fs::create_directories(dir / "assets");
  fs::copy(source_dir() / "assets", dir / "assets", fs::copy_options::recursive);
}

inline std::filesystem::path make_demo_over_small_capture(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  copy_content(dir, {"demo"});
  pipeline::RecordOptions o;
  o.source = "synthetic:" + (source_dir() / "content/synthetic/moving_desk.mrscene").string();
  o.frames = 6;
  o.out = dir / "content/captures/keyboard";
  o.schedule.focus_D = {3.0, 1.75, 0.5};
  o.width = 48;
  o.height = 28;
  o.accum_grid = 1;
  o.ground_truth = false;
  auto r = pipeline::record(o);
  EXPECT_TRUE(r) << r.error().message;
  return dir / "content/demo/desk.mrscene";
}

}  // namespace mrfs::test
