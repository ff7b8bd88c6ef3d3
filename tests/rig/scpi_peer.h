// A small SCPI instrument for tests: listens on an ephemeral loopback port, answers *IDN? and
// SYST:ERR?, records every command and decodes IEEE 488.2 definite-length blocks.
#pragma once

#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace mrfs::test {

class ScpiPeer {
 public:
  enum class Behaviour { normal, queue_error, silent };
  explicit ScpiPeer(Behaviour behaviour = Behaviour::normal);
  ~ScpiPeer();

  int port() const { return port_; }
  std::vector<std::string> commands() const;                // blocks replaced by "<block N bytes>"
  std::map<std::string, std::vector<char>> blocks() const;  // by waveform name

 private:
  void serve();
  void handle(int fd);

  Behaviour behaviour_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<std::string> commands_;
  std::map<std::string, std::vector<char>> blocks_;
};

}  // namespace mrfs::test
