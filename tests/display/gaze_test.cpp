#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "runtime/display/gaze.h"
#include "tests/support/test_support.h"

namespace mrfs::display {
namespace {

constexpr const char* pupil_header =
    "gaze_timestamp,world_index,confidence,norm_pos_x,norm_pos_y,base_data,gaze_point_3d_x,"
    "gaze_point_3d_y,gaze_point_3d_z,eye_center0_3d_x,eye_center0_3d_y,eye_center0_3d_z,"
    "gaze_normal0_x,gaze_normal0_y,gaze_normal0_z,eye_center1_3d_x,eye_center1_3d_y,"
    "eye_center1_3d_z,gaze_normal1_x,gaze_normal1_y,gaze_normal1_z";

// A Pupil Player row for eyes 64 mm apart, 20 mm behind the scene camera, fixating a point
// straight ahead at distance_mm from the eyes' midpoint.
std::string pupil_row(double t_s, double confidence, double distance_mm) {
  const double eye0[3] = {-32, 5, -20}, eye1[3] = {32, 5, -20};
  const double target[3] = {0, 5, -20 + distance_mm};
  auto normal = [&](const double* eye) {
    double d[3] = {target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    return std::to_string(d[0] / n) + "," + std::to_string(d[1] / n) + "," +
           std::to_string(d[2] / n);
  };
  char time[32];
  std::snprintf(time, sizeof time, "%.6f", t_s);
  return std::string(time) + ",12," + std::to_string(confidence) +
         ",0.5,0.5,\"1.0-0 1.0-1\",0,0,0,-32,5,-20," + normal(eye0) + ",32,5,-20," + normal(eye1);
}

std::filesystem::path write(const std::string& name, const std::string& text) {
  const auto path = test::temp_dir() / name;
  std::ofstream(path) << text;
  return path;
}

TEST(Gaze, ClosestApproachOfTheGazeRaysGivesVergence) {
  const double p0[3] = {-32, 0, 0}, p1[3] = {32, 0, 0};
  const double d0[3] = {32, 0, 500}, d1[3] = {-32, 0, 500};
  EXPECT_NEAR(vergence_from_rays_D(p0, d0, p1, d1), 2.0, 1e-9);
  const double ahead[3] = {0, 0, 1};
  EXPECT_EQ(vergence_from_rays_D(p0, ahead, p1, ahead), 0.0);  // parallel: infinity
  const double out0[3] = {-1, 0, 10}, out1[3] = {1, 0, 10};
  EXPECT_EQ(vergence_from_rays_D(p0, out0, p1, out1), 0.0);  // diverging
  // Skew rays (one eye 2 mm higher) still meet near 2 D.
  const double q1[3] = {32, 2, 0}, e1[3] = {-32, -2, 500};
  EXPECT_NEAR(vergence_from_rays_D(p0, d0, q1, e1), 2.0, 0.01);
}

TEST(Gaze, PupilLabsExportGivesSmoothedVergenceAndSkipsLowConfidence) {
  std::string csv = std::string(pupil_header) + "\n";
  for (int i = 0; i < 200; ++i) {  // 200 Hz, fixation jumps from 2 D to 1 D at 0.5 s
    const double t = 1000.0 + i * 0.005;
    csv += pupil_row(t, i % 10 == 3 ? 0.2 : 0.95, i < 100 ? 500.0 : 1000.0) + "\n";
  }
  GazeTraceOptions o;
  o.time_constant_ms = 20.0;
  auto trace = RecordedGaze::load(write("gaze_positions.csv", csv), o);
  ASSERT_TRUE(trace) << trace.error().message;
  const auto& stats = trace.value()->stats();
  EXPECT_EQ(stats.rows, 200);
  EXPECT_EQ(stats.low_confidence, 20);
  EXPECT_EQ(stats.used, 180);
  auto at = [&](double t_s) { return trace.value()->sample_at(int64_t(t_s * 1e9))->vergence_D; };
  EXPECT_NEAR(at(0.45), 2.0, 1e-4);  // times are relative to the first row
  // The step lies between the samples at 0.495 and 0.5 s; 25 ms of filtering later the filter
  // has gone 1 - exp(-25 / 20) of the way (exactly, whatever the sample spacing), and it settles.
  EXPECT_NEAR(at(0.52), 2.0 - (1.0 - std::exp(-25.0 / 20.0)), 1e-3);
  EXPECT_NEAR(at(0.99), 1.0, 1e-3);
  EXPECT_FALSE(trace.value()->sample_at(-1));
}

TEST(Gaze, BadTracesGetErrorsThatNameTheLine) {
  const std::string head = std::string(pupil_header) + "\n";
  auto message = [](const std::string& name, const std::string& text) {
    auto r = RecordedGaze::load(write(name, text));
    return r ? std::string("loaded") : r.error().message;
  };
  const std::string backwards =
      head + pupil_row(2.0, 0.9, 500) + "\n" + pupil_row(1.5, 0.9, 500) + "\n";
  EXPECT_NE(message("a.csv", backwards).find("a.csv:3: time 1.5"), std::string::npos);
  std::string garbage = head + pupil_row(2.0, 0.9, 500) + "\n";
  garbage.replace(garbage.rfind(",32,5,"), 6, ",3x,5,");
  EXPECT_NE(message("b.csv", garbage).find("b.csv:2: eye_center1_3d_x is '3x'"), std::string::npos);
  EXPECT_NE(message("c.csv", "gaze_timestamp,confidence\n1,0.9\n").find("no vergence"),
            std::string::npos);
  EXPECT_NE(message("d.csv", "").find("empty file"), std::string::npos);
  EXPECT_NE(message("e.csv", "t_s,vergence_D\n0,1\n0.1,-2\n").find("e.csv:3: vergence_D -2"),
            std::string::npos);
  EXPECT_NE(message("f.csv", "time,D\n0,1\n").find("must name t_s and vergence_D"),
            std::string::npos);
  EXPECT_NE(message("g.csv", "t_s,vergence_D\n0,nan\n").find("no usable"), std::string::npos);
  EXPECT_NE(message("h.csv", "t_s,vergence_D\n0,1\n0.5,1\n0.2,1\n").find("goes back"),
            std::string::npos);
  // A time no nanosecond count holds: the line's error, not an undefined conversion.
  EXPECT_NE(message("i.csv", "t_s,vergence_D\n0,1\n1e300,1\n").find("i.csv:3: time"),
            std::string::npos);
}

TEST(Gaze, PlainTraceSkipsNaNsAndPlaysBackWithSampleAndHold) {
  GazeTraceOptions o;
  o.time_constant_ms = 0;
  auto trace = RecordedGaze::load(
      write("v.csv", "t_s,vergence_D\n10.0,1.5\n10.1,nan\n10.2,\n10.3,2.5\n"), o);
  ASSERT_TRUE(trace) << trace.error().message;
  EXPECT_EQ(trace.value()->stats().invalid, 2);
  EXPECT_EQ(trace.value()->samples().size(), 2u);
  EXPECT_DOUBLE_EQ(trace.value()->sample_at(250'000'000)->vergence_D, 1.5);
  EXPECT_EQ(trace.value()->sample_at(250'000'000)->t_ns, 0);
  EXPECT_DOUBLE_EQ(trace.value()->sample_at(300'000'000)->vergence_D, 2.5);
}

TEST(Gaze, SimulatedTrackerAddsItsBiasAndNoise) {
  SimulatedTracker exact([](int64_t) { return 2.0; }, 0.3, 0.0);
  EXPECT_DOUBLE_EQ(exact.sample_at(5'000'000)->vergence_D, 2.3);
  SimulatedTracker noisy([](int64_t) { return 2.0; }, 0.0, 0.1, 100.0, 7);
  double sum = 0, sq = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const double v = noisy.sample_at(int64_t(i) * 10'000'000)->vergence_D;
    sum += v;
    sq += v * v;
  }
  const double mean = sum / n, sd = std::sqrt(sq / n - mean * mean);
  EXPECT_NEAR(mean, 2.0, 0.01);
  EXPECT_NEAR(sd, 0.1, 0.01);
  // The same sample reads the same every time (and within one period).
  EXPECT_EQ(noisy.sample_at(123'000'000)->vergence_D, noisy.sample_at(125'000'000)->vergence_D);
}

TEST(Gaze, ControllerFollowsVergenceThenHoldsThenFallsBack) {
  Layout layout;  // 2 panels over 0.6 D
  GazeControllerSettings s;
  s.max_age_ms = 50;
  s.hold_ms = 500;
  s.default_vergence_D = 1.0;
  GazeController controller(layout, s);
  GazeTraceOptions o;
  o.time_constant_ms = 0;
  // 2.5 D until 0.1 s, then nothing (the tracker lost the eyes), then 9 D (beyond the FTL).
  auto trace =
      RecordedGaze::load(write("v.csv", "t_s,vergence_D\n0,2.5\n0.1,2.5\n0.11,nan\n2.0,9\n"), o);
  ASSERT_TRUE(trace) << trace.error().message;
  DisplayState st = controller.update(*trace.value(), 100'000'000);
  EXPECT_EQ(st.state, GazeState::tracking);
  EXPECT_DOUBLE_EQ(st.layout.center_D, 2.5);
  EXPECT_NEAR(st.panel_D[0], 2.8, 1e-12);
  EXPECT_NEAR(st.stack_focus_D.back(), 2.2, 1e-12);
  st = controller.update(*trace.value(), 400'000'000);
  EXPECT_EQ(st.state, GazeState::holding);
  EXPECT_DOUBLE_EQ(st.layout.center_D, 2.5);
  st = controller.update(*trace.value(), 1'000'000'000);
  EXPECT_EQ(st.state, GazeState::fallback);
  EXPECT_DOUBLE_EQ(st.layout.center_D, 1.0);
  st = controller.update(*trace.value(), 2'000'000'000);
  EXPECT_EQ(st.state, GazeState::tracking);
  EXPECT_DOUBLE_EQ(st.measured_vergence_D, 9.0);
  EXPECT_DOUBLE_EQ(st.layout.center_D, 4.0);  // clamped to the display FTL's range
  // A varifocal display is the same machinery with one panel.
  Layout varifocal;
  varifocal.panels = 1;
  varifocal.volume_D = 0;
  GazeController v(varifocal, s);
  st = v.update(*trace.value(), 50'000'000);
  EXPECT_EQ(st.panel_D, (std::vector<double>{2.5}));
  EXPECT_EQ(st.stack_focus_D, (std::vector<double>{2.5}));
}

}  // namespace
}  // namespace mrfs::display
