// The Aravis camera source against Aravis's fake GigE Vision camera on loopback: in-process
// (known images from a fill pattern) and as the standalone arv-fake-gv-camera-0.8 process
// (with lost packets, and killed and restarted for the reconnect). The tests share the GVCP
// port 3956, so ctest runs them one at a time (RESOURCE_LOCK).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <thread>

#include <future>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "runtime/pipeline/record.h"
#include "runtime/rig/aravis_camera.h"
#include "runtime/rig/capture_folder.h"
#include "runtime/rig/fake_gige_camera.h"
#include "tests/support/test_support.h"

namespace mrfs::rig {
namespace {

using namespace std::chrono_literals;

uint8_t pattern_value(uint64_t frame, int x, int y) {
  return uint8_t((x + 2 * y + 3 * frame) % 251);
}

void fill_pattern(uint64_t frame, int w, int h, uint8_t* pixels) {
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) pixels[size_t(y) * w + x] = pattern_value(frame, x, y);
}

// The standalone fake camera, started and killed by the test.
class FakeCameraProcess {
 public:
  explicit FakeCameraProcess(int lost_per_thousand = 0) : lost_(lost_per_thousand) { start(); }
  ~FakeCameraProcess() { kill(); }
  void start() {
    pid_ = ::fork();
    if (pid_ == 0) {
      const std::string ratio = std::to_string(lost_);
      ::execlp("arv-fake-gv-camera-0.8", "arv-fake-gv-camera-0.8", "-i", "127.0.0.1", "-s", "GV01",
               "-r", ratio.c_str(), nullptr);
      ::_exit(127);
    }
  }
  void kill() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }

 private:
  int lost_;
  pid_t pid_ = -1;
};

// Opens the camera, retrying while the fake camera process comes up.
std::unique_ptr<AravisCamera> open_when_up(AravisOptions options) {
  const auto deadline = std::chrono::steady_clock::now() + 15s;
  for (;;) {
    auto camera = AravisCamera::open(options);
    if (camera) return std::move(camera.value());
    if (std::chrono::steady_clock::now() > deadline) {
      ADD_FAILURE() << camera.error().message;
      return nullptr;
    }
  }
}

CaptureConfig small_config(double fps = 60) {
  CaptureConfig c;
  c.width = 128;
  c.height = 76;
  c.exposure_ms = 5;
  c.frame_rate_hz = fps;
  return c;
}

// Complete frames until `count` arrived or the deadline passed; errors are collected, not
// fatal; incomplete frames are counted in `incomplete` when given.
std::vector<Frame> collect(CaptureSource& source, size_t count, std::chrono::seconds limit,
                           std::vector<std::string>* errors = nullptr, int* incomplete = nullptr) {
  std::vector<Frame> frames;
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (frames.size() < count && std::chrono::steady_clock::now() < deadline) {
    auto f = source.next_frame(100ms);
    if (!f) {  // lost (reconnecting): errors return at once, so wait a little before asking again
      if (errors) errors->push_back(f.error().message);
      std::this_thread::sleep_for(20ms);
      continue;
    }
    if (!f.value()) continue;
    if (f.value()->status == FrameStatus::complete)
      frames.push_back(std::move(*f.value()));
    else if (incomplete)
      ++*incomplete;
  }
  return frames;
}

TEST(Pixels, BayerRG8IsDemosaicedToItsColour) {
  const int w = 8, h = 6;
  std::vector<uint8_t> raw(size_t(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)  // R G / G B
      raw[size_t(y) * w + x] = (y % 2 == 0) ? (x % 2 == 0 ? 200 : 100) : (x % 2 == 0 ? 100 : 50);
  auto img = convert_pixels(raw.data(), raw.size(), w, h, PixelFormat::bayer_rg8);
  ASSERT_TRUE(img) << img.error().message;
  EXPECT_NEAR(img.value().at(3, 3, 0), 200 / 255.0f, 1e-3);
  EXPECT_NEAR(img.value().at(3, 3, 1), 100 / 255.0f, 1e-3);
  EXPECT_NEAR(img.value().at(3, 3, 2), 50 / 255.0f, 1e-3);
  const uint8_t mono16[4] = {0xff, 0xff, 0x00, 0x80};
  auto m = convert_pixels(mono16, 4, 2, 1, PixelFormat::mono16);
  ASSERT_TRUE(m);
  EXPECT_FLOAT_EQ(m.value().at(0, 0, 1), 1.0f);
  EXPECT_NEAR(m.value().at(1, 0, 2), 0x8000 / 65535.0f, 1e-6);
  auto short_buffer = convert_pixels(raw.data(), 10, w, h, PixelFormat::mono8);
  ASSERT_FALSE(short_buffer);
  EXPECT_NE(short_buffer.error().message.find("too small"), std::string::npos);
}

TEST(AravisCamera, ServesTheFakeCamerasImagesTaggedWithTheSchedule) {
  auto fake = FakeGigECamera::start("FILL01", fill_pattern);
  ASSERT_TRUE(fake) << fake.error().message;
  AravisOptions options;
  options.device_id = fake.value()->device_id();
  LensSchedule schedule;
  schedule.focus_D = {3.0, 2.0, 1.0};
  schedule.frame_rate_hz = 60;
  schedule.exposure_ms = 5;
  schedule.trigger_phase_ms = 4;
  options.schedule = schedule;
  auto camera = open_when_up(options);
  ASSERT_TRUE(camera);
  ASSERT_TRUE(camera->configure(small_config()));
  EXPECT_EQ(camera->width(), 128);
  EXPECT_EQ(camera->height(), 76);
  ASSERT_TRUE(camera->start());
  EXPECT_FALSE(camera->configure(small_config()));  // not while streaming
  const std::vector<Frame> frames = collect(*camera, 6, 20s);
  ASSERT_EQ(frames.size(), 6u);
  const uint64_t first = frames[0].sequence;
  for (const Frame& f : frames) {
    ASSERT_EQ(f.image.width, 128);
    ASSERT_EQ(f.image.height, 76);
    for (auto [x, y] : {std::pair{0, 0}, {17, 5}, {127, 75}})
      EXPECT_NEAR(f.image.at(x, y, 0), pattern_value(f.sequence, x, y) / 255.0f, 1e-6)
          << "frame " << f.sequence << " at " << x << "," << y;
    EXPECT_EQ(f.status, FrameStatus::complete);
    EXPECT_DOUBLE_EQ(f.focus_D, frame_focus_D(schedule, f.sequence - first));
    EXPECT_DOUBLE_EQ(f.exposure_ms, 5.0);
    EXPECT_GT(f.host_time_ns, 0);
  }
  for (size_t i = 1; i < frames.size(); ++i) EXPECT_GT(frames[i].sequence, frames[i - 1].sequence);
  const StreamStatistics stats = camera->statistics();
  // Margins for a loaded 2-core machine, where the kernel may drop a UDP packet of a 60 fps
  // loopback stream: the 6 frames above are complete and right; of the others at most 2 fail.
  EXPECT_GE(stats.completed, 6u);
  EXPECT_LE(stats.failed, 2u);
  camera->stop();
  EXPECT_FALSE(camera->next_frame(10ms));  // stopped: an error, not a hang
}

// The GigE fake camera accepts a line trigger but streams only when free running or software
// triggered (it does not simulate line pulses), so hardware triggering is checked here at the
// GenICam level: TriggerMode, TriggerSource and the rest read back as configured.
TEST(AravisCamera, ConfigurationReachesTheGenICamFeatures) {
  auto fake = FakeGigECamera::start("CONF01", fill_pattern);
  ASSERT_TRUE(fake) << fake.error().message;
  AravisOptions options;
  options.device_id = fake.value()->device_id();
  auto camera = open_when_up(options);
  ASSERT_TRUE(camera);
  CaptureConfig config = small_config();
  config.trigger = TriggerMode::hardware;
  config.trigger_line = "Line0";
  config.exposure_ms = 7.5;
  config.gain_db = 3;
  ASSERT_TRUE(camera->configure(config));
  EXPECT_EQ(camera->feature("TriggerMode").value(), "On");
  EXPECT_EQ(camera->feature("TriggerSource").value(), "Line0");
  EXPECT_EQ(std::stod(camera->feature("ExposureTimeAbs").value()), 7500.0);
  EXPECT_EQ(camera->feature("PixelFormat").value(), "Mono8");
  config.trigger = TriggerMode::free_run;
  config.pixel_format = PixelFormat::mono16;
  ASSERT_TRUE(camera->configure(config));
  EXPECT_EQ(camera->feature("TriggerMode").value(), "Off");
  EXPECT_EQ(camera->feature("PixelFormat").value(), "Mono16");
  EXPECT_FALSE(camera->feature("NoSuchFeature"));
  config.trigger = TriggerMode::hardware;
  config.trigger_line = "Line7";  // the fake camera has Line0 and Software only
  auto bad = camera->configure(config);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("TriggerSource"), std::string::npos) << bad.error().message;
}

TEST(AravisCamera, BayerFramesArriveDemosaicedAndIdsStayMonotonic) {
  // An RGGB mosaic of one colour: the camera's BayerRG8 frames must come out as that colour.
  auto fake = FakeGigECamera::start("BAYER1", [](uint64_t, int w, int h, uint8_t* px) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        px[size_t(y) * w + x] = (y % 2 == 0) ? (x % 2 == 0 ? 200 : 100) : (x % 2 == 0 ? 100 : 50);
  });
  ASSERT_TRUE(fake) << fake.error().message;
  AravisOptions options;
  options.device_id = fake.value()->device_id();
  auto camera = open_when_up(options);
  ASSERT_TRUE(camera);
  CaptureConfig config = small_config(200);
  config.exposure_ms = 2;
  config.pixel_format = PixelFormat::bayer_rg8;
  ASSERT_TRUE(camera->configure(config));
  ASSERT_TRUE(camera->start());
  // 150 frames: the fake camera's 16-bit frame ids wrap on the way.
  const std::vector<Frame> frames = collect(*camera, 150, 60s);
  ASSERT_EQ(frames.size(), 150u);
  for (size_t i = 1; i < frames.size(); ++i)
    ASSERT_GT(frames[i].sequence, frames[i - 1].sequence) << i;
  EXPECT_LT(frames.back().sequence - frames.front().sequence, 1000u);
  std::printf("frame ids %llu..%llu\n", (unsigned long long)frames.front().sequence,
              (unsigned long long)frames.back().sequence);
  const Frame& f = frames.back();
  EXPECT_NEAR(f.image.at(40, 30, 0), 200 / 255.0f, 1e-3);
  EXPECT_NEAR(f.image.at(40, 30, 1), 100 / 255.0f, 1e-3);
  EXPECT_NEAR(f.image.at(40, 30, 2), 50 / 255.0f, 1e-3);
}

TEST(AravisCamera, UnknownCameraNamesWhatWasFound) {
  AravisOptions options;
  options.device_id = "No-Such-Camera-42";
  auto camera = AravisCamera::open(options);
  ASSERT_FALSE(camera);
  EXPECT_NE(camera.error().message.find("aravis:No-Such-Camera-42"), std::string::npos);
  EXPECT_NE(camera.error().message.find("cameras found"), std::string::npos);
}

// arv-fake-gv-camera-0.8 drops stream packets at the given ratio and Aravis 0.8.26 sends it no
// resend requests, so a frame with a lost packet stays incomplete: the source must hand those
// out marked, count the packets, and keep the complete frames flowing.
TEST(AravisCamera, LossyLoopbackStreamCountsMissingPackets) {
  FakeCameraProcess process(20);  // 2% of the stream packets lost
  AravisOptions options;
  options.device_id = "Aravis-Fake-GV01";
  auto camera = open_when_up(options);
  ASSERT_TRUE(camera);
  CaptureConfig config = small_config(30);
  config.width = 1024;
  config.height = 602;  // 38 packets of 16 kB on loopback: about half the frames lose one
  ASSERT_TRUE(camera->configure(config));
  ASSERT_TRUE(camera->start());
  int incomplete = 0;
  const std::vector<Frame> frames = collect(*camera, 10, 30s, nullptr, &incomplete);
  EXPECT_EQ(frames.size(), 10u);
  EXPECT_GT(incomplete, 0);
  const StreamStatistics stats = camera->statistics();
  EXPECT_EQ(stats.completed, 10u);
  EXPECT_EQ(stats.failed + stats.timed_out, uint64_t(incomplete));
  EXPECT_GT(stats.missing_packets, 0u);
  std::printf("lossy loopback: %llu completed, %llu failed, %llu missing, %llu resent packets\n",
              (unsigned long long)stats.completed, (unsigned long long)stats.failed,
              (unsigned long long)stats.missing_packets, (unsigned long long)stats.resent_packets);
}

TEST(AravisCamera, ReportsALostCameraAndReconnects) {
  FakeCameraProcess process;
  AravisOptions options;
  options.device_id = "Aravis-Fake-GV01";
  options.stall = 300ms;
  options.reconnect_first = 100ms;
  options.reconnect_max = 400ms;
  auto camera = open_when_up(options);
  ASSERT_TRUE(camera);
  ASSERT_TRUE(camera->configure(small_config(30)));
  ASSERT_TRUE(camera->start());
  ASSERT_EQ(collect(*camera, 3, 20s).size(), 3u);

  process.kill();
  // The source says it lost the camera (an error), without hanging.
  std::vector<std::string> errors;
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (errors.empty() && std::chrono::steady_clock::now() < deadline) {
    auto f = camera->next_frame(100ms);
    if (!f) errors.push_back(f.error().message);
  }
  ASSERT_FALSE(errors.empty());
  EXPECT_NE(errors[0].find("control lost"), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find("aravis:Aravis-Fake-GV01"), std::string::npos) << errors[0];

  process.start();
  const std::vector<Frame> after = collect(*camera, 3, 40s, &errors);
  EXPECT_EQ(after.size(), 3u);
  // One kill, one reconnection; on a loaded machine a slow first answer may cost one retry.
  EXPECT_GE(camera->statistics().reconnects, 1u);
  EXPECT_LE(camera->statistics().reconnects, 2u);
  EXPECT_EQ(after.empty() ? 0 : after[0].image.width, 128);  // the configuration came back
}

TEST(AravisCli, RecordsFromTheCameraWithFocusTags) {
  auto fake = FakeGigECamera::start("REC01", fill_pattern);
  ASSERT_TRUE(fake) << fake.error().message;
  const std::filesystem::path out = test::temp_dir() / "recorded";
  std::string log;
  ASSERT_EQ(test::run_command(test::binary_path().string() +
                                  " record --source aravis:" + fake.value()->device_id() +
                                  " --frames 6 --focus 3,1 --fps 60 --exposure-ms 5"
                                  " --size 128x76 --out " +
                                  out.string(),
                              log),
            0)
      << log;
  auto c = load_capture(out);
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_EQ(c.value().frames.size(), 6u);
  EXPECT_EQ(c.value().width, 128);
  // Mono8: stored as the camera's 8-bit linear codes (half channels), not as float.
  EXPECT_EQ(c.value().samples, (image::SampleEncoding{8, image::Transfer::linear}));
  const uint64_t first = c.value().frames[0].sequence;
  LensSchedule schedule;
  schedule.focus_D = {3, 1};
  for (size_t i = 0; i < 6; ++i) {
    const CaptureFrame& f = c.value().frames[i];
    EXPECT_DOUBLE_EQ(f.focus_D, frame_focus_D(schedule, f.sequence - first));
    const image::Image img = read_capture_frame(c.value(), i).value();
    EXPECT_EQ(img.at(9, 4, 1), pattern_value(f.sequence, 9, 4) / 255.0f);
  }
  const auto info = nlohmann::json::parse(c.value().source_info_json);
  EXPECT_EQ(info["statistics"]["completed"].get<int>(), 6);
}

// A recording of `frames` frames from the fake camera into a fresh folder `name`.
pipeline::RecordOptions fake_camera_recording(int frames, const std::string& name) {
  pipeline::RecordOptions o;
  o.source = "aravis:Aravis-Fake-GV01";
  o.frames = frames;
  o.out = test::temp_dir() / name;
  o.schedule.focus_D = {3, 1};
  o.schedule.frame_rate_hz = 30;
  o.schedule.exposure_ms = 5;
  o.camera = small_config(30);
  return o;
}

// Waits (at most 20 s) until the recording in `folder` lists `frames` frames.
void wait_until_listed(const std::filesystem::path& folder, size_t frames) {
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (std::chrono::steady_clock::now() < deadline) {
    auto c = load_capture(folder);
    if (c && c.value().frames.size() >= frames) return;
    std::this_thread::sleep_for(20ms);
  }
}

// `mrfs record`'s path with the camera process killed and restarted mid-recording: every
// complete frame is kept, in order, and the reconnection is in capture.json's statistics.
TEST(AravisRecording, KeepsEveryFrameThroughACameraKilledAndRestarted) {
  FakeCameraProcess process;
  ASSERT_TRUE(open_when_up({.device_id = "Aravis-Fake-GV01"}));
  const pipeline::RecordOptions o = fake_camera_recording(12, "restarted");
  auto recording = std::async(std::launch::async, [&] { return pipeline::record(o); });
  wait_until_listed(o.out, 4);
  process.kill();
  std::this_thread::sleep_for(500ms);
  process.start();
  auto r = recording.get();
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().frames, 12);
  EXPECT_GE(r.value().statistics.reconnects, 1u);
  auto c = load_capture(o.out);
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_EQ(c.value().frames.size(), 12u);
  for (size_t i = 0; i < 12; ++i) {
    EXPECT_TRUE(read_capture_frame(c.value(), i)) << "frame " << i;
    if (i > 0) {
      EXPECT_GT(c.value().frames[i].sequence, c.value().frames[i - 1].sequence);
    }
  }
  const auto info = nlohmann::json::parse(c.value().source_info_json);
  EXPECT_GE(info["statistics"]["reconnects"].get<int>(), 1);
}

// A camera that stops answering ends the recording after give_up_after with an error that says
// so; the frames recorded before stay listed and play back.
TEST(AravisRecording, ACameraThatStopsAnsweringEndsItWithTheFramesKept) {
  FakeCameraProcess process;
  ASSERT_TRUE(open_when_up({.device_id = "Aravis-Fake-GV01"}));
  pipeline::RecordOptions o = fake_camera_recording(1000, "silent");
  o.give_up_after = 2s;
  auto recording = std::async(std::launch::async, [&] { return pipeline::record(o); });
  wait_until_listed(o.out, 3);
  process.kill();
  auto r = recording.get();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("no frame for 2000 ms"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("frames recorded and kept"), std::string::npos);
  auto c = load_capture(o.out);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_GE(c.value().frames.size(), 3u);
  for (size_t i = 0; i < c.value().frames.size(); ++i)
    EXPECT_TRUE(read_capture_frame(c.value(), i)) << "frame " << i;
}

// A frame that timed out is handed out incomplete and counted once among the lost ones (the
// bench once counted it both as incomplete and as timed out).
TEST(StreamStatistics, ATimedOutFrameIsLostOnce) {
  StreamStatistics s;
  s.timed_out = 1;
  EXPECT_EQ(s.lost(), 1u);
  s.failed = 2;
  s.dropped = 3;
  EXPECT_EQ(s.lost(), 6u);
  s.completed = 10;  // complete frames are not lost
  EXPECT_EQ(s.lost(), 6u);
}

TEST(AravisCli, BenchCaptureReportsRateAndDrops) {
  const std::filesystem::path json = test::temp_dir() / "capture.json";
  std::string log;
  ASSERT_EQ(
      test::run_command(test::binary_path().string() +
                            " bench capture --size 256x152 --frames 20 --json " + json.string(),
                        log),
      0)
      << log;
  const auto doc = nlohmann::json::parse(core::read_text_file(json).value());
  EXPECT_EQ(doc["bench"], "capture");
  EXPECT_EQ(doc["frames"].get<int>(), 20);
  EXPECT_GT(doc["fps"].get<double>(), 0.0);  // a rate, measured (not asserted: no timed tests)
  // Every frame that arrived incomplete is among the dropped ones.
  EXPECT_GE(doc["dropped"].get<int>(), doc["incomplete"].get<int>());
  // Every frame that came whole was recorded through the disk queue, or counted as dropped.
  EXPECT_EQ(doc["recording"]["frames_written"].get<int>() +
                doc["recording"]["dropped_writing"].get<int>(),
            20);
  for (const char* format : {"before_float32_rgb", "now_8bit_codes"}) {
    const auto& f = doc["storage"][format];
    EXPECT_GT(f["write_fps"].get<double>(), 0.0) << format;
    EXPECT_GT(f["read_fps"].get<double>(), 0.0) << format;
  }
  // Mono8 frames stored as one channel of 8-bit codes: well under half the float frame's bytes.
  EXPECT_LT(doc["storage"]["now_8bit_codes"]["bytes_per_frame"].get<double>(),
            0.5 * doc["storage"]["before_float32_rgb"]["bytes_per_frame"].get<double>());
}

}  // namespace
}  // namespace mrfs::rig
