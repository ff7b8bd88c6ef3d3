#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "runtime/rig/lens_schedule.h"
#include "runtime/rig/scpi.h"
#include "tests/rig/scpi_peer.h"
#include "tests/support/test_support.h"

namespace mrfs::rig {
namespace {
namespace fs = std::filesystem;

LensSchedule three_focus() {
  LensSchedule s;
  s.focus_D = {4.0, 2.0, 0.5};
  s.frame_rate_hz = 30;
  s.exposure_ms = 10;
  s.trigger_phase_ms = 4;
  s.lens.response_ms = 4;
  return s;
}

TEST(LensSchedule, AlternateSweepsGoNearToFarThenBack) {
  LensSchedule s = three_focus();
  std::vector<double> got;
  for (uint64_t k = 0; k < 7; ++k) got.push_back(frame_focus_D(s, k));
  EXPECT_EQ(got, (std::vector<double>{4, 2, 0.5, 0.5, 2, 4, 4}));
  s.order = SweepOrder::sawtooth;
  EXPECT_EQ(frame_focus_D(s, 3), 4.0);
}

TEST(LensSchedule, DriveIsFlatDuringExposureAndSigmoidBetween) {
  const LensSchedule s = three_focus();
  const double period = 1.0 / 30;
  for (double t : {0.0, 0.004, 0.0099}) EXPECT_DOUBLE_EQ(drive_D(s, t), 4.0);
  for (double t : {period + 0.0001, period + 0.009}) EXPECT_DOUBLE_EQ(drive_D(s, t), 2.0);
  // The transition joins the levels continuously and moves monotonically between them.
  EXPECT_NEAR(drive_D(s, 0.010 + 1e-7), 4.0, 1e-4);
  EXPECT_NEAR(drive_D(s, period - 1e-7), 2.0, 1e-4);
  double last = 4.0;
  for (double t = 0.010; t < period; t += 0.0005) {
    const double d = drive_D(s, t);
    EXPECT_LE(d, last + 1e-12);
    last = d;
  }
  EXPECT_NEAR(drive_D(s, 0.010 + (period - 0.010) / 2), 3.0, 1e-9);  // symmetric sigmoid
}

TEST(LensSchedule, LensFollowsTheDriveAfterTheResponseTime) {
  LensSchedule s = three_focus();
  for (double t : {0.012, 0.02, 0.03, 0.05}) EXPECT_DOUBLE_EQ(lens_D(s, t), drive_D(s, t - 0.004));
  // First order: converges to the level, lagging behind the delayed drive while it moves.
  s.lens.model = LensResponseModel::first_order;
  s.lens.tau_ms = 1.0;
  const double period = 1.0 / 30;
  EXPECT_NEAR(lens_D(s, period + 0.004 + 0.009), 2.0, 1e-3);
  EXPECT_GT(lens_D(s, 0.020), drive_D(s, 0.016));
  // Second order, under-damped: overshoots the level after a step-like transition.
  s.lens.model = LensResponseModel::second_order;
  s.lens.natural_hz = 300;
  s.lens.damping = 0.2;
  s.sigmoid_steepness = 60;  // nearly a step
  std::vector<double> times;
  for (double t = 0.02; t < period + 0.015; t += 1e-4) times.push_back(t);
  const std::vector<double> lens = lens_D_at(s, times);
  EXPECT_LT(*std::min_element(lens.begin(), lens.end()), 2.0 - 0.05);
  EXPECT_NEAR(lens.back(), 2.0, 0.05);
  EXPECT_NEAR(lens_D(s, times.back()), lens.back(), 1e-6);  // same model, other step split
}

TEST(LensSchedule, TriggerPulsesOpenAtThePhase) {
  LensSchedule s = three_focus();
  const double period = 1.0 / 30;
  EXPECT_FALSE(trigger_high(s, 0.0035));
  EXPECT_TRUE(trigger_high(s, 0.0041));
  EXPECT_TRUE(trigger_high(s, 0.0139));
  EXPECT_FALSE(trigger_high(s, 0.0141));
  EXPECT_TRUE(trigger_high(s, 2 * period + 0.005));
  s.trigger_pulse_ms = 1;
  EXPECT_FALSE(trigger_high(s, 0.0052));
  const Window w = exposure_window(s, 2);
  EXPECT_NEAR(w.open_s, 2 * period + 0.004, 1e-12);
  EXPECT_NEAR(w.close_s - w.open_s, 0.010, 1e-12);
}

TEST(LensSchedule, ValidateNamesTheField) {
  LensSchedule s = three_focus();
  s.exposure_ms = 40;
  auto v = validate(s);
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("exposure_ms"), std::string::npos);
  s = three_focus();
  s.focus_D.clear();
  EXPECT_NE(validate(s).error().message.find("focus_D"), std::string::npos);
  s = three_focus();
  s.trigger_phase_ms = -1;
  EXPECT_NE(validate(s).error().message.find("trigger_phase_ms"), std::string::npos);
}

TEST(LensSchedule, JsonRoundTripsAndRejectsUnknownFields) {
  LensSchedule s = three_focus();
  s.lens.model = LensResponseModel::second_order;
  s.order = SweepOrder::sawtooth;
  auto back = schedule_from_json(schedule_to_json(s), "s.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back.value().focus_D, s.focus_D);
  EXPECT_EQ(back.value().lens.model, LensResponseModel::second_order);
  EXPECT_EQ(back.value().order, SweepOrder::sawtooth);
  auto bad = schedule_from_json(R"({"focus_D": [1], "exposure": 3})", "s.json");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("s.json: exposure: unknown field"), std::string::npos);
  EXPECT_FALSE(schedule_from_json(R"({"focus_D": "x"})", "s.json"));
  EXPECT_FALSE(schedule_from_json("[1,", "s.json"));
}

// Every field of a schedule file, given a value of the wrong JSON type, is an error that names
// the file and that field.
TEST(LensSchedule, AWrongTypeInAnyFieldNamesIt) {
  const auto good = nlohmann::json::parse(schedule_to_json(three_focus()));
  auto wrong_type = [](const nlohmann::json& v) {
    return v.is_string() || v.is_array() ? nlohmann::json(5) : nlohmann::json("five");
  };
  int fields = 0;
  for (const auto& [key, value] : good.items()) {
    if (value.is_object()) {  // lens.*
      for (const auto& [k, v] : value.items()) {
        auto doc = good;
        doc[key][k] = wrong_type(v);
        auto r = schedule_from_json(doc.dump(), "s.json");
        ASSERT_FALSE(r) << key << "." << k;
        EXPECT_NE(r.error().message.find("s.json: " + key + "." + k + ": "), std::string::npos)
            << r.error().message;
        ++fields;
      }
    }
    auto doc = good;
    doc[key] = wrong_type(value);
    auto r = schedule_from_json(doc.dump(), "s.json");
    ASSERT_FALSE(r) << key;
    EXPECT_NE(r.error().message.find("s.json: " + key + ": "), std::string::npos) << r.error().message;
    ++fields;
  }
  EXPECT_GE(fields, 12);
}

TEST(LensSchedule, ExportsCsvAndDacCodes) {
  LensSchedule s = three_focus();
  s.volts_per_D = 0.5;
  s.volts_offset = -1;
  auto sig = sample_signal(s, 10000, 0.1);
  ASSERT_TRUE(sig) << sig.error().message;
  ASSERT_EQ(sig.value().t_s.size(), 1000u);
  EXPECT_DOUBLE_EQ(sig.value().drive_V[0], -1 + 0.5 * 4);
  const fs::path dir = test::temp_dir() / "signal_export";
  fs::create_directories(dir);
  ASSERT_TRUE(write_signal_csv(dir / "s.csv", sig.value()));
  std::ifstream csv(dir / "s.csv");
  std::string header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  EXPECT_EQ(header, "t_s,drive_D,drive_V,trigger,lens_D");
  EXPECT_EQ(first.substr(0, 12), "0.000000000,");
  ASSERT_TRUE(write_signal_binary(dir / "drive.bin", dir / "trigger.bin", sig.value(), 2.0));
  EXPECT_EQ(fs::file_size(dir / "drive.bin"), 2000u);
  std::ifstream bin(dir / "drive.bin", std::ios::binary);
  unsigned char b[2];
  bin.read(reinterpret_cast<char*>(b), 2);
  EXPECT_EQ(int16_t(b[0] | (b[1] << 8)), int16_t(std::lround(1.0 / 2.0 * 32767)));
  // A drive past the full scale is refused, not clipped.
  EXPECT_FALSE(write_signal_binary(dir / "d2.bin", dir / "t2.bin", sig.value(), 0.5));
  EXPECT_FALSE(fs::exists(dir / "d2.bin"));
}

TEST(Scpi, UploadsBothChannelsToTheInstrument) {
  test::ScpiPeer peer;
  LensSchedule s = three_focus();
  auto sig = sample_signal(s, 20000, 0.1);
  ASSERT_TRUE(sig);
  auto report = upload_waveform({"127.0.0.1", peer.port()}, sig.value(), 5.0);
  ASSERT_TRUE(report) << report.error().message;
  EXPECT_EQ(report.value().instrument, "mrfs,ScpiPeer,0,1.0");
  const auto blocks = peer.blocks();
  ASSERT_EQ(blocks.count("MRFS_DRIVE"), 1u);
  const std::vector<char>& drive = blocks.at("MRFS_DRIVE");
  ASSERT_EQ(drive.size(), 2 * sig.value().t_s.size());
  const std::vector<int16_t> codes = dac_codes(sig.value().drive_V, 5.0);
  for (size_t i = 0; i < codes.size(); i += 97)
    EXPECT_EQ(int16_t(uint8_t(drive[2 * i]) | (uint8_t(drive[2 * i + 1]) << 8)), codes[i]) << i;
  ASSERT_EQ(blocks.count("MRFS_TRIGGER"), 1u);
  const auto commands = peer.commands();
  EXPECT_NE(std::find(commands.begin(), commands.end(), "SOUR1:FUNC:ARB:SRAT 20000.000000"),
            commands.end());
  EXPECT_EQ(commands.back(), "SYST:ERR?");
}

TEST(Scpi, InstrumentErrorsAndSilenceAreErrors) {
  LensSchedule s = three_focus();
  auto sig = sample_signal(s, 1000, 0.05);
  ASSERT_TRUE(sig);
  {
    test::ScpiPeer peer(test::ScpiPeer::Behaviour::queue_error);
    auto r = upload_waveform({"127.0.0.1", peer.port()}, sig.value(), 5.0);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("Data out of range"), std::string::npos);
  }
  {
    test::ScpiPeer peer(test::ScpiPeer::Behaviour::silent);
    auto r = upload_waveform({"127.0.0.1", peer.port(), std::chrono::milliseconds(200)},
                             sig.value(), 5.0);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("no reply to *IDN?"), std::string::npos);
  }
  // Nobody listening: a clear connection error.
  int closed_port = 0;
  {
    test::ScpiPeer peer;
    closed_port = peer.port();
  }
  auto r =
      upload_waveform({"127.0.0.1", closed_port, std::chrono::milliseconds(500)}, sig.value(), 5.0);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("127.0.0.1:" + std::to_string(closed_port)), std::string::npos);
}

}  // namespace
}  // namespace mrfs::rig
