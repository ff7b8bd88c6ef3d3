// Shared test helpers: paths, a validated GPU context, temporary folders, golden images.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/gpu/context.h"
#include "engine/image/image.h"

namespace mrfs::test {

std::filesystem::path source_dir();
std::filesystem::path shared_data_dir();
std::filesystem::path binary_path();  // the mrfs executable

// A fresh, empty folder under the build's test output, named after the running test.
std::filesystem::path temp_dir();

// One Vulkan context per test binary with validation on (MRFS_VALIDATION=1 from ctest).
// Tests call expect_no_validation_errors() at the end.
gpu::Context& gpu_context();
void expect_no_validation_errors();

// Compares with tests/golden/<name>.png (8-bit, sRGB for colour). Fails unless at least
// 99.5% of the values are within 2/255 and the mean absolute difference is below 0.5/255.
// On failure writes <name>.actual.png and <name>.diff.png to the test output. With
// MRFS_UPDATE_GOLDEN=1 it writes the golden instead (review it before committing).
void expect_matches_golden(const image::Image& actual_srgb_png_values, const std::string& name);

// Every .gltf/.glb under shared/data/gltf, sorted; and a test-name suffix for one of them.
std::vector<std::filesystem::path> shared_models();
std::string model_test_name(const std::filesystem::path& model);

// Makes sure there is an X screen to open windows on: keeps $DISPLAY when it is set, else
// starts a private Xvfb (1280x1024x24, stopped when the test binary exits) and points $DISPLAY
// at it. Returns the display name.
std::string ensure_x_screen();
// Runs a shell command; returns its exit status and fills `output` with stdout+stderr.
int run_command(const std::string& command, std::string& output);

}  // namespace mrfs::test
