// Live gaze against a fake Pupil Capture on loopback: a Pupil Remote REP socket that answers
// SUB_PORT and t (its clock runs 5000 s ahead of ours), and a publisher of gaze datums built
// the way Pupil packs them (topic frame, msgpack map).
#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>
#include <msgpack.h>
#include <zmq.hpp>

#include "runtime/display/gaze.h"
#include "runtime/display/pupil_network.h"

namespace mrfs::display {
namespace {

double local_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int64_t local_ns() { return int64_t(local_s() * 1e9); }

class FakePupilCapture {
 public:
  static constexpr double clock_ahead_s = 5000.0;

  FakePupilCapture() {
    remote_.bind("tcp://127.0.0.1:*");
    publisher_.bind("tcp://127.0.0.1:*");
    remote_.set(zmq::sockopt::rcvtimeo, 50);
    server_ = std::thread([this] { serve(); });
  }
  ~FakePupilCapture() {
    stop_ = true;
    server_.join();
  }
  int remote_port() { return port_of(remote_); }

  // A binocular datum whose rays meet straight ahead at 1/vergence_D metres. Eye 0 is the
  // right eye; older Pupil versions key the eyes with integers, newer with strings.
  void publish_binocular(double vergence_D, double confidence, bool integer_keys) {
    const double z = 1000.0 / vergence_D, eye_x[2] = {32.0, -32.0};
    msgpack_sbuffer buffer;
    msgpack_sbuffer_init(&buffer);
    msgpack_packer pk;
    msgpack_packer_init(&pk, &buffer, msgpack_sbuffer_write);
    msgpack_pack_map(&pk, 5);
    pack_string(pk, "topic");
    pack_string(pk, "gaze.3d.01.");
    pack_string(pk, "confidence");
    msgpack_pack_double(&pk, confidence);
    pack_string(pk, "timestamp");
    msgpack_pack_double(&pk, local_s() + clock_ahead_s);
    for (const char* key : {"eye_centers_3d", "gaze_normals_3d"}) {
      pack_string(pk, key);
      msgpack_pack_map(&pk, 2);
      for (int eye = 0; eye < 2; ++eye) {
        if (integer_keys) msgpack_pack_int(&pk, eye);
        else pack_string(pk, eye == 0 ? "0" : "1");
        double v[3] = {eye_x[eye], 0.0, 0.0};
        if (std::string(key) == "gaze_normals_3d") {
          const double n = std::hypot(eye_x[eye], z);
          v[0] = -eye_x[eye] / n;
          v[2] = z / n;
        }
        msgpack_pack_array(&pk, 3);
        for (double c : v) msgpack_pack_double(&pk, c);
      }
    }
    send("gaze.3d.01.", std::string(buffer.data, buffer.size));
    msgpack_sbuffer_destroy(&buffer);
  }

  // What Pupil sends while only the right pupil is detected: one eye, no vergence.
  void publish_monocular() {
    msgpack_sbuffer buffer;
    msgpack_sbuffer_init(&buffer);
    msgpack_packer pk;
    msgpack_packer_init(&pk, &buffer, msgpack_sbuffer_write);
    msgpack_pack_map(&pk, 2);
    pack_string(pk, "confidence");
    msgpack_pack_double(&pk, 0.9);
    pack_string(pk, "timestamp");
    msgpack_pack_double(&pk, local_s() + clock_ahead_s);
    send("gaze.3d.0.", std::string(buffer.data, buffer.size));
    msgpack_sbuffer_destroy(&buffer);
  }

  void send(const std::string& topic, const std::string& payload) {
    publisher_.send(zmq::buffer(topic), zmq::send_flags::sndmore);
    publisher_.send(zmq::buffer(payload), zmq::send_flags::none);
  }

 private:
  static void pack_string(msgpack_packer& pk, const std::string& s) {
    msgpack_pack_str(&pk, s.size());
    msgpack_pack_str_body(&pk, s.data(), s.size());
  }
  static int port_of(zmq::socket_t& s) {
    const std::string endpoint = s.get(zmq::sockopt::last_endpoint);
    return std::stoi(endpoint.substr(endpoint.rfind(':') + 1));
  }
  void serve() {
    while (!stop_) {
      zmq::message_t request;
      if (!remote_.recv(request, zmq::recv_flags::none)) continue;
      std::string reply = "unknown command";
      if (request.to_string() == "SUB_PORT") reply = std::to_string(port_of(publisher_));
      if (request.to_string() == "t") reply = std::to_string(local_s() + clock_ahead_s);
      remote_.send(zmq::buffer(reply), zmq::send_flags::none);
    }
  }

  zmq::context_t context_{1};
  zmq::socket_t remote_{context_, zmq::socket_type::rep};
  zmq::socket_t publisher_{context_, zmq::socket_type::pub};
  std::thread server_;
  std::atomic<bool> stop_{false};
};

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

// Publishes a vergence at 100 Hz for `ms`.
void stream(FakePupilCapture& peer, double vergence_D, int ms, bool integer_keys) {
  for (int t = 0; t < ms; t += 10) {
    peer.publish_binocular(vergence_D, 0.95, integer_keys);
    sleep_ms(10);
  }
}

TEST(PupilNetwork, TracksThenHoldsThenFallsBackThenTracksAgainAndSkipsMalformedMessages) {
  FakePupilCapture peer;
  auto opened = open_eye_tracker("pupil:127.0.0.1:" + std::to_string(peer.remote_port()));
  ASSERT_TRUE(opened) << opened.error().message;
  auto& tracker = dynamic_cast<PupilNetworkTracker&>(*opened.value());
  EXPECT_NEAR(tracker.stats().clock_offset_s, FakePupilCapture::clock_ahead_s, 0.05);
  Layout layout;
  GazeControllerSettings settings;  // fresh within 50 ms, held for 500 ms, then 1.5 D
  GazeController controller(layout, settings);

  // A subscriber misses what is published before it has joined: stream until gaze arrives.
  for (int i = 0; i < 100 && tracker.stats().used == 0; ++i) stream(peer, 2.0, 50, false);
  stream(peer, 2.0, 300, false);  // past the gap, so the smoothing has settled
  DisplayState s = controller.update(tracker, local_ns());
  EXPECT_EQ(s.state, GazeState::tracking);
  EXPECT_NEAR(s.measured_vergence_D, 2.0, 0.01);

  sleep_ms(200);  // silent: older than 50 ms, younger than 500 ms
  s = controller.update(tracker, local_ns());
  EXPECT_EQ(s.state, GazeState::holding);
  EXPECT_NEAR(s.measured_vergence_D, 2.0, 0.01);

  sleep_ms(600);
  s = controller.update(tracker, local_ns());
  EXPECT_EQ(s.state, GazeState::fallback);
  EXPECT_DOUBLE_EQ(s.measured_vergence_D, settings.default_vergence_D);

  const uint64_t used_before = tracker.stats().used;
  peer.send("gaze.3d.01.", "\xc1 is never msgpack");  // malformed payload
  peer.send("gaze.3d.01.", std::string("\x81\xa1x\x01", 4));  // a map without the fields
  peer.publish_binocular(3.0, 0.2, false);  // below the confidence threshold
  peer.publish_monocular();
  stream(peer, 1.0, 300, true);  // back, with the older integer eye keys
  s = controller.update(tracker, local_ns());
  EXPECT_EQ(s.state, GazeState::tracking);
  EXPECT_NEAR(s.measured_vergence_D, 1.0, 0.01);
  const PupilNetworkStats stats = tracker.stats();
  EXPECT_EQ(stats.malformed, 2u);
  EXPECT_EQ(stats.low_confidence, 1u);
  EXPECT_EQ(stats.monocular, 1u);
  EXPECT_GT(stats.used, used_before + 20);
  EXPECT_EQ(stats.received, stats.used + stats.malformed + stats.low_confidence + stats.monocular);
}

TEST(PupilNetwork, NoPupilRemoteIsAClearErrorNamingTheAddress) {
  PupilNetworkOptions options;
  options.port = 1;  // nothing listens there
  options.timeout_ms = 200;
  auto tracker = PupilNetworkTracker::connect(options);
  ASSERT_FALSE(tracker);
  EXPECT_NE(tracker.error().message.find("tcp://127.0.0.1:1"), std::string::npos)
      << tracker.error().message;
  EXPECT_FALSE(parse_pupil_address("host:99999"));
  EXPECT_FALSE(parse_pupil_address(":50020"));
  auto address = parse_pupil_address("headset.local");
  ASSERT_TRUE(address);
  EXPECT_EQ(address.value().port, 50020);
}

// Bytes from the network decode into a datum or into nothing, quickly: a few bytes that claim
// a container of 2^32 elements are refused before msgpack-c would allocate for them (found by
// tests/fuzz/fuzz_pupil_gaze), and so is a truncated datum.
TEST(PupilGaze, ImpossibleCountsAndTruncatedBytesDecodeToNothing) {
  const std::string huge_array("\xdd\xff\xff\xff\xff\x01", 6);     // array32 of 2^32 - 1
  const std::string huge_map = std::string("\x81\xa1", 2) + "x" + std::string("\xdf\x7f\xff\xff\xff", 5);   // {"x": map32 of 2^31}
  const std::string huge_string("\xdb\x7f\xff\xff\xff", 5);          // str32 of 2 GiB
  for (const std::string& bytes : {huge_array, huge_map, huge_string, std::string("\x85\xa5", 2) + "topic"}) {
    const PupilGazeDatum d = decode_pupil_gaze(bytes);
    EXPECT_FALSE(d.map) << testing::PrintToString(bytes);
    EXPECT_FALSE(d.rays);
  }
  // A datum with everything decodes whole.
  const std::string good = std::string("\x83\xaa", 2) + "confidence" +
                           std::string("\xcb\x3f\xee\x66\x66\x66\x66\x66\x66\xa9", 10) +
                           "timestamp" + std::string("\xcb\x40\x8f\x40\x00\x00\x00\x00\x00\xa5", 10) +
                           "other" + std::string("\x90", 1);
  const PupilGazeDatum d = decode_pupil_gaze(good);
  EXPECT_TRUE(d.map);
  ASSERT_TRUE(d.confidence);
  EXPECT_DOUBLE_EQ(*d.confidence, 0.95);
  ASSERT_TRUE(d.timestamp_s);
  EXPECT_DOUBLE_EQ(*d.timestamp_s, 1000.0);
  EXPECT_FALSE(d.rays);  // no eye centres in it
}

}  // namespace
}  // namespace mrfs::display
