// An Optotune Lens Driver 4 on a pseudo-terminal, for tests: it speaks the protocol of
// runtime/rig/optotune_driver.h on the pty's master side (the driver opens slave_path() as it
// would /dev/ttyACM0), rejects commands with a bad CRC with "N\r\n", and can be told to
// misbehave: corrupt the CRC of its next reply, answer with garbage, or fall silent.
#pragma once

#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace mrfs::test {

class OptotuneSimulator {
 public:
  enum class Fault { none, corrupt_crc, garbage, silent, reject };
  OptotuneSimulator();
  ~OptotuneSimulator();

  const std::string& slave_path() const { return slave_path_; }
  void inject(Fault fault) { fault_ = fault; }  // applies to the next reply (silent: to all)
  void set_temperature_raw(int16_t sixteenths) { temperature_ = sixteenths; }
  int rejected() const { return rejected_; }
  std::vector<std::string> commands() const;

 private:
  void serve();
  void handle(std::string& in);
  void reply(std::vector<uint8_t> data);  // appends the CRC and "\r\n"
  void send_raw(const std::string& s);

  int master_ = -1, keep_slave_open_ = -1;
  std::string slave_path_;
  std::atomic<bool> stop_{false};
  std::atomic<Fault> fault_{Fault::none};
  std::atomic<int> rejected_{0};
  bool started_ = false;
  int16_t current_code_ = 0, power_code_ = 1000;  // 0 D
  char mode_ = 'D';
  std::atomic<int16_t> temperature_{30 * 16};
  mutable std::mutex mutex_;
  std::vector<std::string> commands_;
  std::thread thread_;
};

}  // namespace mrfs::test
