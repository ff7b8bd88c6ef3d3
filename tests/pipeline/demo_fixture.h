// The demo scene copied into a test folder, over a small synthetic recording where the scene
// looks for its capture (<dir>/captures/keyboard): 6 frames (two stacks of 3 focus distances)
// at 48x28, filmed from content/synthetic/moving_desk.
#pragma once

#include <filesystem>

#include <gtest/gtest.h>

#include "runtime/pipeline/record.h"
#include "tests/support/test_support.h"

namespace mrfs::test {

inline std::filesystem::path make_demo_over_small_capture(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  fs::create_directories(dir / "demo");
  fs::copy(source_dir() / "content/demo", dir / "demo", fs::copy_options::recursive);
  pipeline::RecordOptions o;
  o.source = "synthetic:" + (source_dir() / "content/synthetic/moving_desk.mrscene").string();
  o.frames = 6;
  o.out = dir / "captures/keyboard";
  o.schedule.focus_D = {3.0, 1.75, 0.5};
  o.width = 48;
  o.height = 28;
  o.accum_grid = 1;
  o.ground_truth = false;
  auto r = pipeline::record(o);
  EXPECT_TRUE(r) << r.error().message;
  return dir / "demo/desk.mrscene";
}

}  // namespace mrfs::test
