#include "tests/rig/scpi_peer.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>

namespace mrfs::test {

ScpiPeer::ScpiPeer(Behaviour behaviour) : behaviour_(behaviour) {
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  ::listen(listen_fd_, 4);
  thread_ = std::thread([this] { serve(); });
}

ScpiPeer::~ScpiPeer() {
  stop_ = true;
  thread_.join();
  ::close(listen_fd_);
}

std::vector<std::string> ScpiPeer::commands() const {
  std::lock_guard lock(mutex_);
  return commands_;
}

std::map<std::string, std::vector<char>> ScpiPeer::blocks() const {
  std::lock_guard lock(mutex_);
  return blocks_;
}

void ScpiPeer::serve() {
  while (!stop_) {
    pollfd p{listen_fd_, POLLIN, 0};
    if (::poll(&p, 1, 20) != 1) continue;
    const int fd = ::accept(listen_fd_, nullptr, nullptr);
    if (fd < 0) continue;
    handle(fd);
    ::close(fd);
  }
}

// Reads commands until the client closes; a command with a '#' block reads the block's bytes
// by its declared length (they may contain newlines).
void ScpiPeer::handle(int fd) {
  std::string in;
  auto reply = [&](const std::string& s) {
    if (behaviour_ != Behaviour::silent) ::send(fd, s.data(), s.size(), MSG_NOSIGNAL);
  };
  while (!stop_) {
    // Parse whatever complete commands are buffered.
    for (;;) {
      const size_t hash = in.find('#');
      const size_t newline = in.find('\n');
      if (hash != std::string::npos && (newline == std::string::npos || hash < newline)) {
        if (in.size() < hash + 2) break;
        const size_t digits = size_t(in[hash + 1] - '0');
        if (in.size() < hash + 2 + digits) break;
        const size_t length = std::strtoul(in.substr(hash + 2, digits).c_str(), nullptr, 10);
        const size_t data = hash + 2 + digits;
        if (in.size() < data + length + 1) break;
        std::string head = in.substr(0, hash);  // "SOUR1:DATA:ARB:DAC NAME,"
        const size_t space = head.find(' ');
        std::string name = head.substr(space + 1);
        if (!name.empty() && name.back() == ',') name.pop_back();
        std::lock_guard lock(mutex_);
        blocks_[name] =
            std::vector<char>(in.begin() + long(data), in.begin() + long(data + length));
        commands_.push_back(head + "<block " + std::to_string(length) + " bytes>");
        in.erase(0, data + length + 1);
        continue;
      }
      if (newline == std::string::npos) break;
      const std::string command = in.substr(0, newline);
      in.erase(0, newline + 1);
      {
        std::lock_guard lock(mutex_);
        commands_.push_back(command);
      }
      if (command == "*IDN?") reply("mrfs,ScpiPeer,0,1.0\n");
      if (command == "SYST:ERR?")
        reply(behaviour_ == Behaviour::queue_error ? "-222,\"Data out of range\"\n"
                                                   : "+0,\"No error\"\n");
    }
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 20) != 1) continue;
    char buffer[65536];
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) return;
    in.append(buffer, size_t(n));
  }
}

}  // namespace mrfs::test
