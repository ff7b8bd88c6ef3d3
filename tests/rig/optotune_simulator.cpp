#include "tests/rig/optotune_simulator.h"

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <cctype>

#include "runtime/rig/optotune_driver.h"

namespace mrfs::test {

OptotuneSimulator::OptotuneSimulator() {
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  ::grantpt(master_);
  ::unlockpt(master_);
  slave_path_ = ::ptsname(master_);
  // Holding the slave open keeps the master from reporting a hang-up between clients.
  keep_slave_open_ = ::open(slave_path_.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
  termios tio{};
  tcgetattr(keep_slave_open_, &tio);
  cfmakeraw(&tio);
  tcsetattr(keep_slave_open_, TCSANOW, &tio);
  thread_ = std::thread([this] { serve(); });
}

OptotuneSimulator::~OptotuneSimulator() {
  stop_ = true;
  thread_.join();
  ::close(keep_slave_open_);
  ::close(master_);
}

std::vector<std::string> OptotuneSimulator::commands() const {
  std::lock_guard lock(mutex_);
  return commands_;
}

void OptotuneSimulator::send_raw(const std::string& s) {
  if (fault_ == Fault::silent) return;
  if (::write(master_, s.data(), s.size()) < 0) return;
}

void OptotuneSimulator::reply(std::vector<uint8_t> data) {
  std::vector<uint8_t> framed = rig::with_crc(std::move(data));
  const Fault f = fault_.exchange(fault_ == Fault::silent ? Fault::silent : Fault::none);
  if (f == Fault::corrupt_crc) framed.back() ^= 0x5a;
  if (f == Fault::garbage) framed = {0xde, 0xad, 0xbe, 0xef};
  if (f == Fault::reject) framed = {'N'};
  framed.push_back('\r');
  framed.push_back('\n');
  send_raw(std::string(framed.begin(), framed.end()));
}

void OptotuneSimulator::serve() {
  std::string in;
  while (!stop_) {
    pollfd p{master_, POLLIN, 0};
    if (::poll(&p, 1, 10) != 1 || !(p.revents & POLLIN)) continue;
    char buffer[256];
    const ssize_t n = ::read(master_, buffer, sizeof buffer);
    if (n <= 0) continue;
    in.append(buffer, size_t(n));
    handle(in);
  }
}

// Consumes complete commands from `in`: their length follows from the first two letters.
void OptotuneSimulator::handle(std::string& in) {
  for (;;) {
    if (!started_) {
      const size_t at = in.find("Start");
      if (at == std::string::npos) return;
      in.erase(0, at + 5);
      started_ = true;
      send_raw("Ready\r\n");
      continue;
    }
    if (in.size() < 2) return;
    const std::string head = in.substr(0, 2);
    size_t length = 0;
    if (head == "Aw" || head == "Ar" || head == "Mw")
      length = 6;
    else if (head == "Pw" || head == "Pr")
      length = 10;
    else if (head == "TC")
      length = 5;
    else {  // not a command: say so and resynchronise on the next byte
      in.erase(0, 1);
      ++rejected_;
      send_raw("N\r\n");
      continue;
    }
    if (in.size() < length) return;
    const std::vector<uint8_t> cmd(in.begin(), in.begin() + long(length));
    in.erase(0, length);
    {
      std::lock_guard lock(mutex_);
      std::string letters;  // "MwCA", "TCA": the command's leading letters
      for (size_t i = 0; i + 2 < length && std::isalpha(cmd[i]); ++i) letters += char(cmd[i]);
      commands_.push_back(letters);
    }
    const uint16_t crc = uint16_t(cmd[length - 2] | cmd[length - 1] << 8);
    if (crc != rig::crc16_arc(std::span(cmd.data(), length - 2))) {
      ++rejected_;
      send_raw("N\r\n");
      continue;
    }
    const auto be = [&](size_t i) { return int16_t(uint16_t(cmd[i] << 8 | cmd[i + 1])); };
    const auto with16 = [](std::vector<uint8_t> v, int16_t x) {
      v.push_back(uint8_t(uint16_t(x) >> 8));
      v.push_back(uint8_t(uint16_t(x) & 0xff));
      return v;
    };
    if (head == "Aw")
      current_code_ = be(2);
    else if (head == "Ar")
      reply(with16({'A'}, current_code_));
    else if (head == "Mw") {
      mode_ = char(cmd[2]);
      reply({'M', uint8_t(mode_), 'A'});
    } else if (head == "Pw")
      power_code_ = be(4);
    else if (head == "Pr")
      reply(with16({'P', 'D'}, power_code_));
    else if (head == "TC")
      reply(with16({'T', 'A'}, temperature_));
  }
}

}  // namespace mrfs::test
