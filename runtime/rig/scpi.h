// Uploading the lens drive signal and the camera trigger to an arbitrary-waveform generator
// over SCPI on TCP (port 5025, the LXI raw-socket convention), in the dialect of the Keysight
// 33500 series that most two-channel generators accept: channel 1 carries the drive, channel 2
// the trigger pulses, both as int16 DAC codes in IEEE 488.2 definite-length blocks.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::rig {

struct ScpiTarget {
  std::string host = "127.0.0.1";
  int port = 5025;
  std::chrono::milliseconds timeout{3000};  // per connect, send and reply
};

// A line-oriented SCPI connection; every call fails with a message naming host:port instead of
// blocking past the timeout.
class ScpiConnection {
 public:
  static core::Result<ScpiConnection> open(const ScpiTarget& target);
  ScpiConnection(ScpiConnection&& other) noexcept;
  ScpiConnection& operator=(ScpiConnection&&) = delete;
  ~ScpiConnection();

  core::Status send(const std::string& command);  // appends the newline
  // A command followed by an IEEE 488.2 block "#<n><length><bytes>" and the newline.
  core::Status send_block(const std::string& command_prefix, const std::vector<char>& bytes);
  core::Result<std::string> query(const std::string& command);  // the reply line, without "\n"

 private:
  ScpiConnection(int fd, ScpiTarget target) : fd_(fd), target_(std::move(target)) {}
  core::Status write_all(const char* data, size_t size);
  std::string where() const;

  int fd_ = -1;
  ScpiTarget target_;
  std::string pending_;  // bytes received after the last reply line
};

// The first reply line in `pending` (bytes received so far), without its "\n" or "\r\n", taken
// out of it; nothing while no line is complete.
std::optional<std::string> take_reply_line(std::string& pending);
// A SYST:ERR? reply: ok for "+0,..." or "0,..." (the queue is empty), else an error starting
// with `where` that quotes the instrument.
core::Status check_error_reply(const std::string& reply, const std::string& where);

struct UploadReport {
  std::string instrument;  // the *IDN? reply
  size_t samples = 0;
};

// Uploads a sampled signal to both channels, sets the sample rate and amplitudes (the drive's
// full scale; the trigger swings 0-5 V), syncs the channels, turns the outputs on and checks
// SYST:ERR? for errors the instrument queued.
core::Result<UploadReport> upload_waveform(const ScpiTarget& target, const SampledSignal& signal,
                                           double full_scale_V);

}  // namespace mrfs::rig
