#include "runtime/rig/scpi.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace mrfs::rig {

using core::make_error;

namespace {

int remaining_ms(std::chrono::steady_clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - std::chrono::steady_clock::now());
  return left.count() > 0 ? int(left.count()) : 0;
}

}  // namespace

core::Result<ScpiConnection> ScpiConnection::open(const ScpiTarget& target) {
  const std::string where = "SCPI " + target.host + ":" + std::to_string(target.port);
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(target.host.c_str(), std::to_string(target.port).c_str(), &hints, &found) != 0 ||
      !found)
    return make_error(where + ": cannot resolve the host");
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) {
    freeaddrinfo(found);
    return make_error(where + ": socket: " + std::strerror(errno));
  }
  const int rc = ::connect(fd, found->ai_addr, found->ai_addrlen);
  freeaddrinfo(found);
  if (rc != 0 && errno != EINPROGRESS) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return make_error(where + ": cannot connect: " + why);
  }
  pollfd p{fd, POLLOUT, 0};
  if (::poll(&p, 1, int(target.timeout.count())) != 1) {
    ::close(fd);
    return make_error(where + ": no connection within " + std::to_string(target.timeout.count()) +
                      " ms");
  }
  int error = 0;
  socklen_t len = sizeof error;
  getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &len);
  if (error != 0) {
    ::close(fd);
    return make_error(where + ": cannot connect: " + std::strerror(error));
  }
  return ScpiConnection(fd, target);
}

ScpiConnection::ScpiConnection(ScpiConnection&& other) noexcept
    : fd_(other.fd_), target_(std::move(other.target_)), pending_(std::move(other.pending_)) {
  other.fd_ = -1;
}

ScpiConnection::~ScpiConnection() {
  if (fd_ >= 0) ::close(fd_);
}

std::string ScpiConnection::where() const {
  return "SCPI " + target_.host + ":" + std::to_string(target_.port);
}

core::Status ScpiConnection::write_all(const char* data, size_t size) {
  const auto deadline = std::chrono::steady_clock::now() + target_.timeout;
  while (size > 0) {
    pollfd p{fd_, POLLOUT, 0};
    if (::poll(&p, 1, remaining_ms(deadline)) != 1)
      return make_error(where() + ": the instrument stopped taking data");
    const ssize_t n = ::send(fd_, data, size, MSG_NOSIGNAL);
    if (n < 0 && errno != EAGAIN && errno != EINTR)
      return make_error(where() + ": send: " + std::strerror(errno));
    if (n > 0) {
      data += n;
      size -= size_t(n);
    }
  }
  return core::ok_status();
}

core::Status ScpiConnection::send(const std::string& command) {
  const std::string line = command + "\n";
  return write_all(line.data(), line.size());
}

core::Status ScpiConnection::send_block(const std::string& prefix, const std::vector<char>& bytes) {
  const std::string length = std::to_string(bytes.size());
  const std::string head = prefix + "#" + std::to_string(length.size()) + length;
  if (auto s = write_all(head.data(), head.size()); !s) return s;
  if (auto s = write_all(bytes.data(), bytes.size()); !s) return s;
  return write_all("\n", 1);
}

std::optional<std::string> take_reply_line(std::string& pending) {
  const size_t end = pending.find('\n');
  if (end == std::string::npos) return std::nullopt;
  std::string line = pending.substr(0, end);
  pending.erase(0, end + 1);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

core::Status check_error_reply(const std::string& r, const std::string& where) {
  if (r.rfind("+0,", 0) == 0 || r.rfind("0,", 0) == 0) return core::ok_status();
  return make_error(where + ": the instrument reported: " + r);
}

core::Result<std::string> ScpiConnection::query(const std::string& command) {
  if (auto s = send(command); !s) return s.error();
  const auto deadline = std::chrono::steady_clock::now() + target_.timeout;
  constexpr size_t max_reply = 1 << 16;
  for (;;) {
    if (auto line = take_reply_line(pending_)) return *line;
    if (pending_.size() > max_reply)
      return make_error(where() + ": reply to " + command + " has no end of line");
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, remaining_ms(deadline)) != 1)
      return make_error(where() + ": no reply to " + command + " within " +
                        std::to_string(target_.timeout.count()) + " ms");
    char buffer[4096];
    const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
    if (n == 0) return make_error(where() + ": the instrument closed the connection");
    if (n < 0 && errno != EAGAIN && errno != EINTR)
      return make_error(where() + ": recv: " + std::strerror(errno));
    if (n > 0) pending_.append(buffer, size_t(n));
  }
}

namespace {

std::vector<char> little_endian_bytes(const std::vector<int16_t>& codes) {
  std::vector<char> bytes(codes.size() * 2);
  for (size_t i = 0; i < codes.size(); ++i) {
    const uint16_t u = uint16_t(codes[i]);
    bytes[2 * i] = char(u & 0xff);
    bytes[2 * i + 1] = char(u >> 8);
  }
  return bytes;
}

// The instrument's error queue: "+0,\"No error\"" when empty.
core::Status check_errors(ScpiConnection& scpi, const std::string& where) {
  auto reply = scpi.query("SYST:ERR?");
  if (!reply) return reply.error();
  return check_error_reply(reply.value(), where);
}

}  // namespace

core::Result<UploadReport> upload_waveform(const ScpiTarget& target, const SampledSignal& signal,
                                           double full_scale_V) {
  const std::string where = "SCPI " + target.host + ":" + std::to_string(target.port);
  if (signal.t_s.empty()) return make_error(where + ": no samples to upload");
  if (!(full_scale_V > 0)) return make_error(where + ": full scale must be positive");
  auto opened = ScpiConnection::open(target);
  if (!opened) return opened.error();
  ScpiConnection& scpi = opened.value();
  UploadReport report;
  auto idn = scpi.query("*IDN?");
  if (!idn) return idn.error();
  report.instrument = idn.value();
  report.samples = signal.t_s.size();

  std::vector<int16_t> trigger(signal.trigger.size());
  for (size_t i = 0; i < trigger.size(); ++i) trigger[i] = signal.trigger[i] ? 32767 : 0;
  const struct {
    int channel;
    const char* name;
    std::vector<int16_t> codes;
    double amplitude_Vpp;
    double offset_V;
  } channels[] = {{1, "MRFS_DRIVE", dac_codes(signal.drive_V, full_scale_V), 2 * full_scale_V, 0},
                  {2, "MRFS_TRIGGER", trigger, 5.0, 2.5}};
  const std::string rate = std::to_string(signal.rate_hz);
  for (const std::string& c : {std::string("*CLS"), std::string("FORM:BORD SWAP")})
    if (auto s = scpi.send(c); !s) return s.error();
  for (const auto& ch : channels) {
    const std::string src = "SOUR" + std::to_string(ch.channel);
    if (auto s = scpi.send(src + ":DATA:VOL:CLE"); !s) return s.error();
    if (auto s =
            scpi.send_block(src + ":DATA:ARB:DAC " + ch.name + ",", little_endian_bytes(ch.codes));
        !s)
      return s.error();
    for (const std::string& c :
         {src + ":FUNC ARB", src + ":FUNC:ARB " + ch.name, src + ":FUNC:ARB:SRAT " + rate,
          src + ":VOLT " + std::to_string(ch.amplitude_Vpp),
          src + ":VOLT:OFFS " + std::to_string(ch.offset_V)})
      if (auto s = scpi.send(c); !s) return s.error();
    if (auto s = check_errors(scpi, where + " channel " + std::to_string(ch.channel)); !s)
      return s.error();
  }
  for (const std::string& c :
       {std::string("FUNC:ARB:SYNC"), std::string("OUTP1 ON"), std::string("OUTP2 ON")})
    if (auto s = scpi.send(c); !s) return s.error();
  if (auto s = check_errors(scpi, where); !s) return s.error();
  return report;
}

}  // namespace mrfs::rig
