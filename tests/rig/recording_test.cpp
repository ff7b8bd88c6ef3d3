#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"

#include "engine/image/exr_io.h"
#include "runtime/rig/playback_source.h"
#include "runtime/rig/recorder.h"
#include "runtime/rig/stack_assembler.h"
#include "tests/support/test_support.h"

namespace mrfs::rig {
namespace {
namespace fs = std::filesystem;
using namespace std::chrono_literals;

Frame make_frame(uint64_t sequence, double focus_D, int64_t t_ns, float value = 0.5f) {
  Frame f;
  f.sequence = sequence;
  f.focus_D = focus_D;
  f.device_time_ns = t_ns;
  f.exposure_ms = 10;
  f.image = image::Image(8, 4, 3, value);
  f.image.at(0, 0, 0) = float(sequence);
  return f;
}

fs::path fresh(const std::string& name) {
  const fs::path dir = test::temp_dir() / name;
  fs::remove_all(dir);
  return dir;
}

// Records 5 frames 10 ms apart into `dir`.
Capture record_five(const fs::path& dir) {
  Capture header;
  header.source = "test";
  header.stack_size = 5;
  auto rec = CaptureRecorder::create(dir, header);
  EXPECT_TRUE(rec) << rec.error().message;
  for (uint64_t i = 0; i < 5; ++i)
    EXPECT_TRUE(rec.value().append(make_frame(i, 4.0 - i, int64_t(i) * 10'000'000)));
  return rec.value().capture();
}

TEST(Recorder, WritesACaptureThatLoadsBack) {
  const fs::path dir = fresh("recorder_basic");
  record_five(dir);
  auto c = load_capture(dir);
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_EQ(c.value().frames.size(), 5u);
  EXPECT_EQ(c.value().source, "test");
  EXPECT_EQ(c.value().stack_size, 5u);
  EXPECT_DOUBLE_EQ(c.value().frames[3].focus_D, 1.0);
  auto img = read_capture_frame(c.value(), 4);
  ASSERT_TRUE(img);
  EXPECT_FLOAT_EQ(img.value().at(0, 0, 0), 4.0f);
  // A second recording into the same folder is refused and changes nothing.
  auto again = CaptureRecorder::create(dir, Capture{});
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("already holds a capture"), std::string::npos);
  EXPECT_EQ(load_capture(dir).value().frames.size(), 5u);
}

TEST(Recorder, RejectsFramesThatDoNotFit) {
  auto rec = CaptureRecorder::create(fresh("recorder_bad"), Capture{});
  ASSERT_TRUE(rec);
  ASSERT_TRUE(rec.value().append(make_frame(0, 1, 100)));
  Frame other = make_frame(1, 1, 200);
  other.image = image::Image(4, 4, 3, 0);
  EXPECT_FALSE(rec.value().append(other));
  EXPECT_FALSE(rec.value().append(make_frame(2, 1, 50)));  // time going backwards
  EXPECT_EQ(load_capture(rec.value().capture().folder).value().frames.size(), 1u);
}

// A frame as an integer-format camera delivers it: codes decoded by decode_sample.
Frame coded_frame(uint64_t sequence, image::SampleEncoding samples, int w = 64, int h = 48) {
  Frame f = make_frame(sequence, 2.0, int64_t(sequence) * 10'000'000);
  f.samples = samples;
  f.image = image::Image(w, h, 3);
  uint32_t code = uint32_t(sequence * 7919);
  for (float& v : f.image.pixels) {
    code = code * 1103515245u + 12345u;  // every code range covered, noise-like (a worst case)
    v = samples.integer() ? image::decode_sample((code >> 8) & samples.max_code(), samples)
                          : float(code >> 8) / 16777216.0f;
  }
  return f;
}

// 8- and 16-bit frames are stored as their codes (half and unsigned int channels) and read
// back as exactly the floats the camera delivered; capture.json says how they are stored.
TEST(Recorder, StoresFramesAtTheSourcesBitDepthAndReadsThemBackExactly) {
  for (const image::SampleEncoding samples :
       {image::SampleEncoding{8, image::Transfer::linear}, {8, image::Transfer::srgb},
        {16, image::Transfer::linear}, {32, image::Transfer::linear}}) {
    const fs::path dir = fresh("recorder_bits_" + std::to_string(samples.bits) +
                               image::transfer_name(samples.transfer));
    auto rec = CaptureRecorder::create(dir, Capture{});
    ASSERT_TRUE(rec);
    std::vector<Frame> frames;
    for (uint64_t i = 0; i < 3; ++i) {
      frames.push_back(coded_frame(i, samples));
      ASSERT_TRUE(rec.value().append(frames.back()));
    }
    auto c = load_capture(dir);
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(c.value().samples, samples) << image::describe(samples);
    for (size_t i = 0; i < 3; ++i) {
      auto img = read_capture_frame(c.value(), i);
      ASSERT_TRUE(img) << img.error().message;
      EXPECT_EQ(image::to_rgb(img.value()).pixels, frames[i].image.pixels)
          << image::describe(samples) << " frame " << i;
    }
    auto stored = image::read_exr(dir / c.value().frames[0].file);
    ASSERT_TRUE(stored);
    const auto expected_type = samples.bits == 8    ? image::ExrChannelType::half
                               : samples.bits == 16 ? image::ExrChannelType::uint32
                                                    : image::ExrChannelType::float32;
    EXPECT_EQ(stored.value().channel_types[0], expected_type) << image::describe(samples);
    // Playback hands the frames on with their encoding, so a re-recording keeps it too.
    auto playback = PlaybackSource::open(dir, {.realtime = false});
    ASSERT_TRUE(playback) << playback.error().message;
    ASSERT_TRUE(playback.value()->start());
    auto f = playback.value()->next_frame(100ms);
    ASSERT_TRUE(f && f.value());
    EXPECT_EQ(f.value()->samples, samples);
  }
}

// The same noisy 8-bit frame takes about half the bytes stored as codes as it took as floats.
TEST(Recorder, EightBitFramesTakeHalfTheBytesOfFloat) {
  const Frame frame = coded_frame(1, {8, image::Transfer::linear}, 256, 150);
  Frame as_float = frame;
  as_float.samples = {};
  uintmax_t bytes[2] = {};
  for (int i = 0; i < 2; ++i) {
    const fs::path dir = fresh(i == 0 ? "recorder_size_codes" : "recorder_size_float");
    auto rec = CaptureRecorder::create(dir, Capture{});
    ASSERT_TRUE(rec.value().append(i == 0 ? frame : as_float));
    bytes[i] = fs::file_size(dir / rec.value().capture().frames[0].file);
  }
  EXPECT_LT(double(bytes[0]), 0.6 * double(bytes[1])) << bytes[0] << " vs " << bytes[1];
}

TEST(Recorder, RefusesFramesOfAnotherBitDepth) {
  auto rec = CaptureRecorder::create(fresh("recorder_mixed_bits"), Capture{});
  ASSERT_TRUE(rec.value().append(coded_frame(0, {8, image::Transfer::linear})));
  auto other = rec.value().append(coded_frame(1, {16, image::Transfer::linear}));
  ASSERT_FALSE(other);
  EXPECT_NE(other.error().message.find("16-bit linear samples, the recording 8-bit linear"),
            std::string::npos)
      << other.error().message;
  Frame odd = coded_frame(2, {8, image::Transfer::linear});
  odd.samples.bits = 12;
  EXPECT_FALSE(rec.value().append(odd));
}

// A capture written before samples were recorded (float frames, no "samples") reads as before;
// a frame of an integer capture holding a value that is no code is an error naming the pixel.
TEST(Recorder, OldFloatCapturesReadAsBeforeAndStrayValuesAreErrors) {
  const fs::path dir = fresh("recorder_old_format");
  record_five(dir);
  auto text = core::read_text_file(dir / "capture.json");
  ASSERT_TRUE(text);
  auto doc = nlohmann::json::parse(text.value());
  ASSERT_TRUE(doc.contains("samples"));
  doc.erase("samples");
  ASSERT_TRUE(core::write_text_file_atomically(dir / "capture.json", doc.dump()));
  auto old = load_capture(dir);
  ASSERT_TRUE(old) << old.error().message;
  EXPECT_FALSE(old.value().samples.integer());
  auto img = read_capture_frame(old.value(), 4);
  ASSERT_TRUE(img);
  EXPECT_FLOAT_EQ(img.value().at(0, 0, 0), 4.0f);
  EXPECT_FLOAT_EQ(img.value().at(1, 0, 0), 0.5f);

  // The same float frames claimed to be 8-bit codes: 0.5 is not a code.
  doc["samples"] = {{"bits", 8}, {"transfer", "linear"}};
  ASSERT_TRUE(core::write_text_file_atomically(dir / "capture.json", doc.dump()));
  auto claimed = load_capture(dir);
  ASSERT_TRUE(claimed);
  auto stray = read_capture_frame(claimed.value(), 4);
  ASSERT_FALSE(stray);
  EXPECT_NE(stray.error().message.find("frame_000004.exr: channel 1 at (0, 0) is 0.5"),
            std::string::npos)
      << stray.error().message;
  for (const char* bad : {R"({"bits": 12, "transfer": "linear"})", R"({"bits": 8, "transfer": "log"})",
                          R"({"bits": "8", "transfer": "linear"})", R"(8)"}) {
    doc["samples"] = nlohmann::json::parse(bad);
    ASSERT_TRUE(core::write_text_file_atomically(dir / "capture.json", doc.dump()));
    auto refused = load_capture(dir);
    ASSERT_FALSE(refused) << bad;
    EXPECT_NE(refused.error().message.find("samples"), std::string::npos) << refused.error().message;
  }
}

// When the disk falls behind, frames that find the queue full are dropped and counted; the
// queued ones are all written, in order.
TEST(RecordingQueue, DropsAndCountsWhatTheFullQueueHasNoRoomFor) {
  const fs::path dir = fresh("queue_drops");
  auto rec = CaptureRecorder::create(dir, Capture{});
  ASSERT_TRUE(rec);
  RecordingQueue queue(rec.value(), 2);
  queue.hold();  // the disk "stalls"
  int accepted = 0;
  for (uint64_t i = 0; i < 5; ++i) accepted += queue.push(make_frame(i, 1, int64_t(i) * 1000));
  EXPECT_EQ(accepted, 2);
  EXPECT_EQ(queue.dropped(), 3u);
  queue.release();
  for (uint64_t i = 5; i < 7; ++i)  // a source that can wait loses nothing
    EXPECT_TRUE(queue.push(make_frame(i, 1, int64_t(i) * 1000), {}, true));
  ASSERT_TRUE(queue.finish());
  EXPECT_EQ(queue.written(), 4u);
  EXPECT_EQ(queue.deepest(), 2u);
  auto c = load_capture(dir);
  ASSERT_TRUE(c);
  std::vector<uint64_t> sequences;
  for (const auto& f : c.value().frames) sequences.push_back(f.sequence);
  EXPECT_EQ(sequences, (std::vector<uint64_t>{0, 1, 5, 6}));
}

// A small file system that fills up mid-recording: the error says disk full, every listed frame
// is whole and plays back, and no temporary file is left (needs root to mount; CI is root).
TEST(RecordingQueue, ADiskFullRecordingKeepsEveryWholeFrameAndSaysDiskFull) {
  const fs::path mount = fresh("disk_full_mount");
  fs::create_directories(mount);
  const std::string target = mount.string();
  if (std::system(("mount -t tmpfs -o size=400k tmpfs " + target + " 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << "cannot mount a small tmpfs here (not root)";
  struct Unmount {
    std::string at;
    ~Unmount() { (void)std::system(("umount " + at).c_str()); }
  } unmount{target};
  auto rec = CaptureRecorder::create(mount / "cap", Capture{});
  ASSERT_TRUE(rec);
  RecordingQueue queue(rec.value(), 4);
  int pushed = 0;
  while (pushed < 200 && queue.push(coded_frame(uint64_t(pushed), {8, image::Transfer::linear}, 128, 76), {}, true))
    ++pushed;
  const core::Status done = queue.finish();
  ASSERT_FALSE(done) << "400 KiB cannot hold 200 frames";
  EXPECT_NE(done.error().message.find("disk full"), std::string::npos) << done.error().message;
  auto c = load_capture(mount / "cap");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_GT(c.value().frames.size(), 2u);
  EXPECT_EQ(c.value().frames.size(), queue.written());
  for (size_t i = 0; i < c.value().frames.size(); ++i)
    EXPECT_TRUE(read_capture_frame(c.value(), i)) << "frame " << i;
  for (const auto& e : fs::directory_iterator(mount / "cap"))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST(Recorder, ACutOffRecordingPlaysBackUpToItsLastWholeFrame) {
  const fs::path dir = fresh("recorder_cut");
  record_five(dir);
  // What a kill during frame 6 leaves: its temporary EXR half written, capture.json untouched.
  {
    std::ofstream partial(dir / "frame_000005.exr.tmp-1234", std::ios::binary);
    partial << "v/1\x01 half an EXR";
  }
  auto source = PlaybackSource::open(dir, {.realtime = false});
  ASSERT_TRUE(source) << source.error().message;
  ASSERT_TRUE(source.value()->start());
  int frames = 0;
  while (!source.value()->finished()) {
    auto f = source.value()->next_frame(0ms);
    ASSERT_TRUE(f) << f.error().message;
    ASSERT_TRUE(f.value());
    EXPECT_EQ(f.value()->image.channels, 3);
    ++frames;
  }
  EXPECT_EQ(frames, 5);
}

// A clock the playback waits on by advancing it.
struct FakeClock {
  int64_t t = 1'000'000'000;
  PlaybackOptions options(bool loop = false) {
    PlaybackOptions o;
    o.loop = loop;
    o.now_ns = [this] { return t; };
    o.wait_until_ns = [this](int64_t until) { t = std::max(t, until); };
    return o;
  }
};

TEST(Playback, PacesFramesByTheirTimestamps) {
  const fs::path dir = fresh("playback_pacing");
  record_five(dir);
  FakeClock clock;
  auto source = PlaybackSource::open(dir, clock.options());
  ASSERT_TRUE(source);
  PlaybackSource& p = *source.value();
  ASSERT_TRUE(p.start());
  const int64_t start = clock.t;
  auto f0 = p.next_frame(5ms);
  ASSERT_TRUE(f0.value());
  EXPECT_EQ(clock.t, start);
  auto early = p.next_frame(5ms);  // frame 1 is due 10 ms in: not within 5 ms
  ASSERT_TRUE(early);
  EXPECT_FALSE(early.value());
  EXPECT_EQ(clock.t, start + 5'000'000);
  auto f1 = p.next_frame(20ms);
  ASSERT_TRUE(f1.value());
  EXPECT_EQ(f1.value()->sequence, 1u);
  EXPECT_EQ(clock.t, start + 10'000'000);
  // Twice as fast: the next frame comes 5 ms later.
  p.set_speed(2.0);
  auto f2 = p.next_frame(100ms);
  ASSERT_TRUE(f2.value());
  EXPECT_EQ(clock.t, start + 15'000'000);
  // Seek back: frame 0 again, due at once.
  p.seek(0);
  auto again = p.next_frame(0ms);
  ASSERT_TRUE(again.value());
  EXPECT_EQ(again.value()->sequence, 0u);
}

TEST(Playback, LoopsWithContinuousTimeAndSequence) {
  const fs::path dir = fresh("playback_loop");
  record_five(dir);
  FakeClock clock;
  auto source = PlaybackSource::open(dir, clock.options(true));
  ASSERT_TRUE(source);
  ASSERT_TRUE(source.value()->start());
  std::vector<Frame> frames;
  for (int i = 0; i < 12; ++i) {
    auto f = source.value()->next_frame(1000ms);
    ASSERT_TRUE(f && f.value());
    frames.push_back(std::move(*f.value()));
  }
  EXPECT_FALSE(source.value()->finished());
  EXPECT_EQ(frames[5].sequence, 5u);  // 0..4, then the second pass continues the count
  EXPECT_DOUBLE_EQ(frames[5].focus_D, 4.0);
  for (size_t i = 1; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].device_time_ns - frames[i - 1].device_time_ns, 10'000'000) << i;
    EXPECT_EQ(frames[i].host_time_ns - frames[i - 1].host_time_ns, 10'000'000) << i;
  }
  EXPECT_EQ(source.value()->statistics().completed, 12u);
}

TEST(Playback, BadFoldersAreErrors) {
  auto missing = PlaybackSource::open(test::temp_dir() / "no_such_capture");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("capture.json"), std::string::npos);
  EXPECT_FALSE(PlaybackSource::open(test::temp_dir(), {.speed = -1}));
}

LensSchedule three() {
  LensSchedule s;
  s.focus_D = {3, 2, 1};
  return s;
}

TEST(StackAssembler, GroupsAlternatingSweepsNearToFar) {
  StackAssembler assembler(three(), 2);
  const LensSchedule s = three();
  std::vector<AssembledStack> stacks;
  for (uint64_t k = 0; k < 9; ++k)
    if (auto st = assembler.push(make_frame(100 + k, frame_focus_D(s, k), int64_t(k))))
      stacks.push_back(std::move(*st));
  ASSERT_EQ(stacks.size(), 3u);
  for (const AssembledStack& st : stacks) {
    ASSERT_EQ(st.frames.size(), 3u);
    EXPECT_DOUBLE_EQ(st.frames[0].focus_D, 3);
    EXPECT_DOUBLE_EQ(st.frames[2].focus_D, 1);
  }
  EXPECT_EQ(stacks[1].capture_order, (std::vector<size_t>{2, 1, 0}));  // the far-to-near sweep
  EXPECT_EQ(stacks[1].frames[0].sequence, 105u);
  // The ring of focus 0 holds its last two frames: sequences 105 and 106.
  ASSERT_EQ(assembler.ring(0).size(), 2u);
  EXPECT_EQ(assembler.ring(0)[0].sequence, 105u);
  EXPECT_EQ(assembler.ring(0)[1].sequence, 106u);
}

TEST(StackAssembler, ADroppedFrameDropsItsStackOnly) {
  StackAssembler assembler(three(), 2);
  const LensSchedule s = three();
  int complete = 0;
  for (uint64_t k = 0; k < 9; ++k) {
    if (k == 4) continue;  // lost in stack 1
    Frame f = make_frame(k, frame_focus_D(s, k), int64_t(k));
    if (k == 7) f.status = FrameStatus::incomplete;  // a broken frame in stack 2
    if (assembler.push(std::move(f))) ++complete;
  }
  EXPECT_EQ(complete, 1);
  EXPECT_EQ(assembler.dropped_stacks(), 1u);  // stack 1; stack 2 is still pending
}

}  // namespace
}  // namespace mrfs::rig
