#include <fstream>

#include <gtest/gtest.h>

#include "engine/image/png_io.h"
#include "runtime/rig/laser_calibration.h"
#include "tests/support/test_support.h"

namespace mrfs::rig {
namespace {
namespace fs = std::filesystem;

std::vector<double> phases(double from, double to, double step) {
  std::vector<double> p;
  for (double t = from; t <= to + 1e-9; t += step) p.push_back(t);
  return p;
}

double recover(double response_ms, double noise, LensResponseModel model = LensResponseModel::delay,
               uint32_t seed = 1) {
  LaserSimulation sim;
  sim.schedule = calibration_schedule(response_ms);
  sim.schedule.lens.model = model;
  sim.noise_sigma = noise;
  sim.seed = seed;
  const auto p = phases(0.0, 9.0, 0.25);
  const std::vector<LaserImage> images = simulate_laser_images(sim, p);
  auto cal = calibrate_response_time(images);
  EXPECT_TRUE(cal) << cal.error().message;
  return cal ? cal.value().response_ms : -1;
}

TEST(LaserCalibration, TheLineShrinksToASpotAtTheResponseTime) {
  LaserSimulation sim;
  sim.schedule = calibration_schedule(4.0);
  const double at[] = {1.0, 4.0, 7.0};
  const auto images = simulate_laser_images(sim, at);
  const double early = measure_line_length(images[0].image).value();
  const double right = measure_line_length(images[1].image).value();
  const double late = measure_line_length(images[2].image).value();
  EXPECT_LT(right, 8.0);  // a spot: about its own diameter
  EXPECT_GT(early, right + 4.0);
  EXPECT_GT(late, right + 4.0);
}

TEST(LaserCalibration, RecoversTheSimulatedResponseTime) {
  for (double t_r : {4.0, 2.7, 5.35}) EXPECT_NEAR(recover(t_r, 0.0), t_r, 0.25) << t_r;
}

TEST(LaserCalibration, RecoversItWithNoiseInTheImages) {
  for (uint32_t seed : {1u, 2u, 3u})
    EXPECT_NEAR(recover(4.0, 0.04, LensResponseModel::delay, seed), 4.0, 0.25);
}

TEST(LaserCalibration, FirstOrderLensSettlesJustAfterTheDeadTime) {
  // After the 4 ms dead time the lens needs about a time constant (tau = 0.5 ms) more to
  // settle: the calibration finds the phase where it has, which is what the trigger needs.
  const double settled = recover(4.0, 0.02, LensResponseModel::first_order);
  EXPECT_GT(settled, 4.0 + 0.5 * 0.5);
  EXPECT_LT(settled, 4.0 + 3 * 0.5);
}

TEST(LaserCalibration, BadImagesAreNamed) {
  std::vector<LaserImage> images(6);
  for (size_t i = 0; i < images.size(); ++i) {
    images[i].phase_ms = double(i);
    images[i].image = image::Image(32, 24, 1, 0.05f);
    images[i].name = "dark_" + std::to_string(i) + ".png";
  }
  auto cal = calibrate_response_time(images);
  ASSERT_FALSE(cal);
  EXPECT_NE(cal.error().message.find("dark_0.png: no laser spot"), std::string::npos);
}

// A phase in a file name that no trigger sweep has (a run of 230 digits) is that file's error.
TEST(LaserCalibration, AnImpossiblePhaseInAFileNameIsAnErrorNamingTheFile) {
  const fs::path dir = test::temp_dir();
  const std::string name = "phase_" + std::string(230, '9') + "ms.png";  // 255 bytes at most
  ASSERT_TRUE(image::write_png(dir / name, image::Image(8, 8, 1, 0.5f), image::PngEncoding::raw));
  auto images = load_laser_images(dir);
  ASSERT_FALSE(images);
  EXPECT_NE(images.error().message.find("is not a trigger phase"), std::string::npos)
      << images.error().message;
}

TEST(LaserCalibration, LoadsPhasesFromNamesOrASidecar) {
  const fs::path base = test::temp_dir();
  const fs::path dir = base / "laser_images";
  fs::remove_all(dir);
  fs::create_directories(dir);
  LaserSimulation sim;
  sim.schedule = calibration_schedule(4.0);
  const auto p = phases(0.0, 9.0, 0.5);
  for (const LaserImage& li : simulate_laser_images(sim, p))
    ASSERT_TRUE(image::write_png(dir / li.name, li.image, image::PngEncoding::raw));
  auto loaded = load_laser_images(dir);
  ASSERT_TRUE(loaded) << loaded.error().message;
  EXPECT_EQ(loaded.value().size(), p.size());
  auto cal = calibrate_response_time(loaded.value());
  ASSERT_TRUE(cal);
  EXPECT_NEAR(cal.value().response_ms, 4.0, 0.25);

  const fs::path other = base / "laser_sidecar";
  fs::remove_all(other);
  fs::create_directories(other);
  fs::copy_file(dir / "phase_4.000ms.png", other / "a.png");
  std::ofstream(other / "phases.csv") << "file,phase_ms\na.png,4.0\n";
  auto one = load_laser_images(other);
  ASSERT_TRUE(one) << one.error().message;
  EXPECT_DOUBLE_EQ(one.value()[0].phase_ms, 4.0);
  fs::copy_file(dir / "phase_4.000ms.png", other / "unnamed.png");
  auto missing = load_laser_images(other);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("unnamed.png: no phase"), std::string::npos);
}

}  // namespace
}  // namespace mrfs::rig
