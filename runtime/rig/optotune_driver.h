// The Optotune Lens Driver 4 (EL-E-4) serial protocol: 115200 baud 8N1 over its USB CDC port.
// After "Start" the driver answers "Ready\r\n"; every command after that is binary, with a
// CRC-16/ARC (polynomial 0xA001 reflected, initial value 0) of its bytes appended low byte
// first, and every reply ends with its own CRC and "\r\n". A command whose CRC is wrong is
// answered with "N\r\n".
//
//   set current       "Aw" int16 BE code (mA * 4096 / 292.84)            no reply
//   read current      "Ar" 0 0                    -> "A"  int16 BE  CRC \r\n
//   focal power mode  "MwCA"                      -> "MCA" CRC \r\n
//   current mode      "MwDA"                      -> "MDA" CRC \r\n
//   set focal power   "PwDA" int16 BE ((D + 5) * 200) 0 0                 no reply
//   read focal power  "PrDA" 0 0 0 0              -> "PD" int16 BE  CRC \r\n
//   read temperature  "TCA"                       -> "TA" int16 BE (1/16 degC) CRC \r\n
//
// Every read waits at most the timeout; a reply that is short, too long, has a bad CRC or the
// wrong header is an error naming the port and the bytes, never a hang.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "runtime/rig/lens_driver.h"

namespace mrfs::rig {

// CRC-16/ARC of bytes (the check value of "123456789" is 0xBB3D).
uint16_t crc16_arc(std::span<const uint8_t> bytes);

// bytes + CRC (low byte first).
std::vector<uint8_t> with_crc(std::vector<uint8_t> bytes);

inline constexpr double optotune_max_current_mA = 292.84;

// Checks a reply line as the driver sent it (up to and including "\r\n") to a query answered by
// `header`, `payload` data bytes, the CRC and "\r\n": the data bytes, or an error that starts
// with `what` and shows the bytes ("N" is the driver refusing the command's CRC).
core::Result<std::vector<uint8_t>> check_optotune_reply(std::span<const uint8_t> reply,
                                                        const std::string& header,
                                                        size_t payload, const std::string& what);

class OptotuneDriver final : public LensDriver {
 public:
  // Opens the port (a tty or pseudo-terminal), sets 115200 8N1 raw, and does the handshake.
  static core::Result<std::unique_ptr<OptotuneDriver>> open(
      const std::string& port, std::chrono::milliseconds timeout = std::chrono::milliseconds(500));
  ~OptotuneDriver() override;

  std::string describe() const override { return "optotune:" + port_; }
  core::Status set_focal_power(double diopters) override;
  core::Result<double> focal_power() override;
  core::Status set_current(double milliamps) override;
  core::Result<double> current() override;
  core::Result<double> temperature_C() override;

 private:
  OptotuneDriver(int fd, std::string port, std::chrono::milliseconds timeout)
      : fd_(fd), port_(std::move(port)), timeout_(timeout) {}
  core::Status write_bytes(const std::vector<uint8_t>& bytes);
  // Reads one reply line (up to "\r\n"), at most max_bytes long.
  core::Result<std::vector<uint8_t>> read_reply(size_t max_bytes);
  // Sends a command and checks the reply: header bytes, then `payload` data bytes, CRC, \r\n.
  core::Result<std::vector<uint8_t>> query(const std::vector<uint8_t>& command,
                                           const std::string& header, size_t payload);
  core::Status set_mode(char mode);

  int fd_ = -1;
  std::string port_;
  std::chrono::milliseconds timeout_;
  char mode_ = 0;  // 'C' focal power or 'D' current, once set
};

}  // namespace mrfs::rig
