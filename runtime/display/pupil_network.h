// Live gaze from Pupil Capture through its network API (Pupil Remote and the IPC backbone).
//
// Pupil Remote is a ZeroMQ REP socket (port 50020 by default): "SUB_PORT" answers the port of
// the backbone's publisher, "t" the Pupil clock in seconds. The tracker subscribes to
// "gaze.3d." there; each message is a topic frame and a msgpack map. Binocular datums
// (gaze.3d.01.) carry eye_centers_3d and gaze_normals_3d per eye (keys "0" and "1", or the
// integers 0 and 1 in older versions; eye 0 is the right eye; mm in world-camera coordinates)
// and give the vergence where the two rays pass closest, as the recorded reader computes it.
// Pupil sends binocular datums only while both pupils are confidently detected and mixes in
// monocular ones (gaze.3d.0., gaze.3d.1.) otherwise: those carry no vergence (their 3D gaze
// point lies at an assumed depth) and are counted, not used, so the controller holds.
// The same confidence threshold and smoothing as recorded traces apply. Pupil's clock is not
// reset: its offset from the local steady clock is estimated from "t" round trips (the one
// with the shortest round trip wins), so a datum's age is known when a frame asks for it.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "engine/core/result.h"
#include "runtime/display/eye_tracker.h"
#include "runtime/display/gaze.h"

namespace mrfs::display {

struct PupilNetworkOptions {
  std::string host = "127.0.0.1";
  int port = 50020;  // Pupil Remote
  GazeTraceOptions filter;
  int clock_round_trips = 8;
  int timeout_ms = 2000;  // for each Pupil Remote request
};

struct PupilNetworkStats {
  uint64_t received = 0;        // gaze messages
  uint64_t used = 0;            // binocular, confident, with usable geometry
  uint64_t monocular = 0;       // one eye only: no vergence
  uint64_t low_confidence = 0;  // below filter.min_confidence
  uint64_t malformed = 0;       // not a topic and a msgpack map with the expected fields
  double clock_offset_s = 0;    // Pupil time minus local steady time
  double round_trip_ms = 0;     // of the "t" request the offset came from
};

// Parses "HOST[:PORT]" (the part after pupil: in --gaze).
core::Result<PupilNetworkOptions> parse_pupil_address(const std::string& address);

// A gaze datum's msgpack payload, decoded into what the tracker uses. Bytes from the network
// can be anything: what is not a msgpack map, or a field of another type, is simply absent
// (tests/fuzz feeds it arbitrary bytes).
struct PupilGazeDatum {
  bool map = false;  // the payload is a msgpack map
  std::optional<double> confidence, timestamp_s;
  // Eye centre 0, gaze normal 0, eye centre 1, gaze normal 1 (mm, scene camera), when all are
  // there as 3 numbers.
  std::optional<std::array<double, 12>> rays;
};
PupilGazeDatum decode_pupil_gaze(std::string_view payload);

class PupilNetworkTracker : public EyeTracker {
 public:
  // Asks Pupil Remote for the subscription port and the clock, subscribes, and starts
  // receiving on a thread of its own. Fails, naming the address, when Pupil Remote does not
  // answer within the timeout.
  static core::Result<std::unique_ptr<PupilNetworkTracker>> connect(
      const PupilNetworkOptions& options);
  ~PupilNetworkTracker() override;

  // A live tracker: t_ns is taken to be now, on the caller's clock; the newest sample comes
  // back with t_ns minus its age, so GazeController sees how fresh it is.
  std::optional<GazeSample> sample_at(int64_t t_ns) override;
  std::string describe() const override;
  PupilNetworkStats stats() const;

 private:
  struct Sockets;  // ZeroMQ context and sockets (pupil_network.cpp)
  explicit PupilNetworkTracker(PupilNetworkOptions options);
  void receive_loop();
  void handle(const std::string& topic, const std::string& payload);

  PupilNetworkOptions options_;
  std::unique_ptr<Sockets> sockets_;
  std::thread receiver_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  PupilNetworkStats stats_;
  std::optional<GazeSample> latest_;  // t_ns on the local steady clock
  VergenceSmoother smoother_;
  int sub_port_ = 0;
};

}  // namespace mrfs::display
