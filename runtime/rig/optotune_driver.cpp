#include "runtime/rig/optotune_driver.h"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

namespace mrfs::rig {

using core::make_error;

uint16_t crc16_arc(std::span<const uint8_t> bytes) {
  uint16_t crc = 0;
  for (uint8_t b : bytes) {
    crc ^= b;
    for (int i = 0; i < 8; ++i)
      crc = (crc & 1) ? uint16_t((crc >> 1) ^ 0xA001) : uint16_t(crc >> 1);
  }
  return crc;
}

std::vector<uint8_t> with_crc(std::vector<uint8_t> bytes) {
  const uint16_t crc = crc16_arc(bytes);
  bytes.push_back(uint8_t(crc & 0xff));
  bytes.push_back(uint8_t(crc >> 8));
  return bytes;
}

namespace {

std::string hex(std::span<const uint8_t> bytes) {
  std::string out;
  char b[4];
  for (size_t i = 0; i < bytes.size() && i < 32; ++i) {
    std::snprintf(b, sizeof b, "%02x ", bytes[i]);
    out += b;
  }
  if (!out.empty()) out.pop_back();
  return out.empty() ? "(nothing)" : out;
}

std::vector<uint8_t> bytes_of(const std::string& s) {
  return std::vector<uint8_t>(s.begin(), s.end());
}

void append_int16_be(std::vector<uint8_t>& out, int v) {
  const uint16_t u = uint16_t(int16_t(v));
  out.push_back(uint8_t(u >> 8));
  out.push_back(uint8_t(u & 0xff));
}

// The command's letters ("TCA", "PrDA"), for messages.
std::string command_name(const std::vector<uint8_t>& command) {
  std::string name;
  for (uint8_t c : command)
    if (c >= 'A' && c <= 'z') name += char(c);
  return name;
}

int16_t int16_be(const uint8_t* p) {
  return int16_t(uint16_t(p[0] << 8 | p[1]));
}

}  // namespace

core::Result<std::unique_ptr<OptotuneDriver>> OptotuneDriver::open(
    const std::string& port, std::chrono::milliseconds timeout) {
  const int fd = ::open(port.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0)
    return make_error(port + ": cannot open the lens driver's port: " + std::strerror(errno));
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) {
    ::close(fd);
    return make_error(port + ": not a serial port");
  }
  cfmakeraw(&tio);
  cfsetispeed(&tio, B115200);
  cfsetospeed(&tio, B115200);
  tio.c_cflag &= ~(CSTOPB | PARENB | CSIZE);
  tio.c_cflag |= CS8 | CLOCAL | CREAD;
  if (tcsetattr(fd, TCSANOW, &tio) != 0) {
    ::close(fd);
    return make_error(port + ": cannot set 115200 8N1");
  }
  tcflush(fd, TCIOFLUSH);
  std::unique_ptr<OptotuneDriver> driver(new OptotuneDriver(fd, port, timeout));
  if (auto s = driver->write_bytes(bytes_of("Start")); !s) return s.error();
  auto reply = driver->read_reply(16);
  if (!reply) return make_error(reply.error().message + " (handshake)");
  if (reply.value() != bytes_of("Ready\r\n"))
    return make_error(port + ": handshake: expected \"Ready\", got " + hex(reply.value()));
  return driver;
}

OptotuneDriver::~OptotuneDriver() {
  if (fd_ >= 0) ::close(fd_);
}

core::Result<std::vector<uint8_t>> check_optotune_reply(std::span<const uint8_t> r,
                                                        const std::string& header,
                                                        size_t payload, const std::string& what) {
  const std::vector<uint8_t> bytes(r.begin(), r.end());
  if (bytes == bytes_of("N\r\n"))
    return make_error(what + ": the driver rejected the command (CRC)");
  const size_t expected = header.size() + payload + 4;
  if (r.size() != expected || !std::equal(header.begin(), header.end(), r.begin()) ||
      r[expected - 2] != '\r' || r[expected - 1] != '\n')
    return make_error(what + ": unexpected bytes " + hex(bytes));
  const std::span<const uint8_t> data = r.first(header.size() + payload);
  const uint16_t crc = uint16_t(r[data.size()] | r[data.size() + 1] << 8);
  if (crc != crc16_arc(data)) return make_error(what + ": CRC mismatch in " + hex(bytes));
  return std::vector<uint8_t>(data.begin() + long(header.size()), data.end());
}

core::Status OptotuneDriver::write_bytes(const std::vector<uint8_t>& bytes) {
  size_t done = 0;
  const auto deadline = std::chrono::steady_clock::now() + timeout_;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += size_t(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR)
      return make_error(port_ + ": write: " + std::strerror(errno));
    if (std::chrono::steady_clock::now() > deadline)
      return make_error(port_ + ": the lens driver does not take data");
    pollfd p{fd_, POLLOUT, 0};
    ::poll(&p, 1, 10);
  }
  return core::ok_status();
}

core::Result<std::vector<uint8_t>> OptotuneDriver::read_reply(size_t max_bytes) {
  std::vector<uint8_t> got;
  const auto deadline = std::chrono::steady_clock::now() + timeout_;
  for (;;) {
    const size_t n = got.size();
    if (n >= 2 && got[n - 2] == '\r' && got[n - 1] == '\n') return got;
    if (n >= max_bytes)
      return make_error(port_ + ": reply longer than " + std::to_string(max_bytes) +
                        " bytes without an end: " + hex(got));
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    pollfd p{fd_, POLLIN, 0};
    if (left.count() <= 0 || ::poll(&p, 1, int(left.count())) != 1)
      return make_error(port_ + ": no complete reply within " + std::to_string(timeout_.count()) +
                        " ms; got " + hex(got));
    if (p.revents & (POLLHUP | POLLERR)) return make_error(port_ + ": the port closed");
    uint8_t b = 0;
    const ssize_t r = ::read(fd_, &b, 1);  // byte by byte: never read past the reply's end
    if (r == 1)
      got.push_back(b);
    else if (r == 0 || (errno != EAGAIN && errno != EINTR))
      return make_error(port_ + ": the port closed");
  }
}

core::Result<std::vector<uint8_t>> OptotuneDriver::query(const std::vector<uint8_t>& command,
                                                         const std::string& header,
                                                         size_t payload) {
  tcflush(fd_, TCIFLUSH);  // bytes left over from an earlier, failed exchange are stale
  if (auto s = write_bytes(with_crc(command)); !s) return s.error();
  const size_t expected = header.size() + payload + 4;
  auto reply = read_reply(expected);
  if (!reply) return reply.error();
  return check_optotune_reply(reply.value(), header, payload,
                              port_ + ": reply to " + command_name(command));
}

core::Status OptotuneDriver::set_mode(char mode) {
  if (mode_ == mode) return core::ok_status();
  auto r = query({'M', 'w', uint8_t(mode), 'A'}, std::string("M") + mode + "A", 0);
  if (!r) return r.error();
  mode_ = mode;
  return core::ok_status();
}

core::Status OptotuneDriver::set_focal_power(double diopters) {
  if (!std::isfinite(diopters) || diopters < -5 || diopters > 5)
    return make_error(port_ + ": focal power " + std::to_string(diopters) +
                      " D outside the driver's -5..5 D");
  if (auto s = set_mode('C'); !s) return s;
  std::vector<uint8_t> cmd = {'P', 'w', 'D', 'A'};
  append_int16_be(cmd, int(std::lround((diopters + 5.0) * 200.0)));
  cmd.push_back(0);
  cmd.push_back(0);
  return write_bytes(with_crc(cmd));
}

core::Result<double> OptotuneDriver::focal_power() {
  auto r = query({'P', 'r', 'D', 'A', 0, 0, 0, 0}, "PD", 2);
  if (!r) return r.error();
  return int16_be(r.value().data()) / 200.0 - 5.0;
}

core::Status OptotuneDriver::set_current(double milliamps) {
  if (!std::isfinite(milliamps) || std::abs(milliamps) > optotune_max_current_mA)
    return make_error(port_ + ": current " + std::to_string(milliamps) + " mA outside +-" +
                      std::to_string(optotune_max_current_mA) + " mA");
  if (auto s = set_mode('D'); !s) return s;
  std::vector<uint8_t> cmd = {'A', 'w'};
  append_int16_be(cmd, int(std::lround(milliamps * 4096.0 / optotune_max_current_mA)));
  return write_bytes(with_crc(cmd));
}

core::Result<double> OptotuneDriver::current() {
  auto r = query({'A', 'r', 0, 0}, "A", 2);
  if (!r) return r.error();
  return int16_be(r.value().data()) * optotune_max_current_mA / 4096.0;
}

core::Result<double> OptotuneDriver::temperature_C() {
  auto r = query({'T', 'C', 'A'}, "TA", 2);
  if (!r) return r.error();
  return int16_be(r.value().data()) * 0.0625;
}

}  // namespace mrfs::rig
