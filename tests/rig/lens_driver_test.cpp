#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cmath>

#include <gtest/gtest.h>

#include "runtime/rig/optotune_driver.h"
#include "runtime/rig/simulated_lens.h"
#include "tests/rig/optotune_simulator.h"

namespace mrfs::rig {
namespace {

using test::OptotuneSimulator;

TEST(Crc16Arc, MatchesTheCatalogueCheckValue) {
  const std::string check = "123456789";
  EXPECT_EQ(crc16_arc(std::span(reinterpret_cast<const uint8_t*>(check.data()), check.size())),
            0xBB3D);
  const std::vector<uint8_t> framed = with_crc({'T', 'C', 'A'});
  ASSERT_EQ(framed.size(), 5u);
  EXPECT_EQ(crc16_arc(std::span(framed.data(), 3)), uint16_t(framed[3] | framed[4] << 8));
}

TEST(OptotuneDriver, HandshakesSetsAndReadsBack) {
  OptotuneSimulator sim;
  auto driver = OptotuneDriver::open(sim.slave_path());
  ASSERT_TRUE(driver) << driver.error().message;
  LensDriver& lens = *driver.value();
  ASSERT_TRUE(lens.set_focal_power(1.25));
  auto power = lens.focal_power();
  ASSERT_TRUE(power) << power.error().message;
  EXPECT_NEAR(power.value(), 1.25, 1.0 / 200);
  ASSERT_TRUE(lens.set_current(-100.0));
  auto current = lens.current();
  ASSERT_TRUE(current) << current.error().message;
  EXPECT_NEAR(current.value(), -100.0, optotune_max_current_mA / 4096);
  sim.set_temperature_raw(int16_t(36.5 * 16));
  auto t = lens.temperature_C();
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_DOUBLE_EQ(t.value(), 36.5);
  // Focal power mode was set once, then current mode.
  const auto commands = sim.commands();
  EXPECT_EQ(std::count(commands.begin(), commands.end(), "MwCA"), 1);
  EXPECT_EQ(std::count(commands.begin(), commands.end(), "MwDA"), 1);
  EXPECT_EQ(sim.rejected(), 0);
  EXPECT_FALSE(lens.set_focal_power(7.0));  // outside the driver's range: refused before sending
}

TEST(OptotuneDriver, BadRepliesAreErrorsNotHangs) {
  OptotuneSimulator sim;
  // A generous reply timeout: on a loaded machine the simulator's thread may wait its turn.
  auto driver = OptotuneDriver::open(sim.slave_path(), std::chrono::milliseconds(1000));
  ASSERT_TRUE(driver) << driver.error().message;
  LensDriver& lens = *driver.value();

  sim.inject(OptotuneSimulator::Fault::corrupt_crc);
  auto r = lens.temperature_C();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("CRC mismatch"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find(sim.slave_path()), std::string::npos);

  sim.inject(OptotuneSimulator::Fault::garbage);
  r = lens.temperature_C();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("unexpected bytes de ad be ef"), std::string::npos)
      << r.error().message;

  sim.inject(OptotuneSimulator::Fault::reject);
  r = lens.focal_power();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("rejected"), std::string::npos) << r.error().message;

  ASSERT_TRUE(lens.temperature_C());  // the driver is usable again after each fault

  sim.inject(OptotuneSimulator::Fault::silent);
  const auto start = std::chrono::steady_clock::now();
  r = lens.temperature_C();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("no complete reply within 1000 ms"), std::string::npos);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
}

TEST(OptotuneDriver, SimulatorRejectsCommandsWithABadCrc) {
  OptotuneSimulator sim;
  const int fd = ::open(sim.slave_path().c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(fd, 0);
  termios tio{};
  tcgetattr(fd, &tio);
  cfmakeraw(&tio);
  tcsetattr(fd, TCSANOW, &tio);
  auto read_line = [&] {
    std::string got;
    while (got.size() < 2 || got.substr(got.size() - 2) != "\r\n") {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 2000) != 1) break;
      char c;
      if (::read(fd, &c, 1) != 1) break;
      got += c;
    }
    return got;
  };
  ASSERT_EQ(::write(fd, "Start", 5), 5);
  EXPECT_EQ(read_line(), "Ready\r\n");
  std::vector<uint8_t> cmd = with_crc({'T', 'C', 'A'});
  cmd[3] ^= 1;
  ASSERT_EQ(::write(fd, cmd.data(), cmd.size()), ssize_t(cmd.size()));
  EXPECT_EQ(read_line(), "N\r\n");
  EXPECT_EQ(sim.rejected(), 1);
  ::close(fd);
}

TEST(OptotuneDriver, PortsThatAreNotTheDriver) {
  auto missing = OptotuneDriver::open("/nonexistent/ttyACM9");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("/nonexistent/ttyACM9"), std::string::npos);
  auto not_tty = OptotuneDriver::open("/dev/null");
  ASSERT_FALSE(not_tty);
  EXPECT_NE(not_tty.error().message.find("not a serial port"), std::string::npos);
  OptotuneSimulator sim;
  sim.inject(OptotuneSimulator::Fault::silent);
  // The simulator answers the handshake only after "Start"; a silent one times out.
  auto silent = OptotuneDriver::open(sim.slave_path(), std::chrono::milliseconds(100));
  ASSERT_FALSE(silent);
  EXPECT_NE(silent.error().message.find("handshake"), std::string::npos);
}

TEST(SimulatedLens, FollowsSetPointsAfterTheResponseTime) {
  double now = 0;
  LensResponse response;
  response.response_ms = 4;
  SimulatedLens lens(
      response, [&] { return now; }, 0.5);
  ASSERT_TRUE(lens.set_focal_power(2.0));
  now = 0.0039;
  EXPECT_DOUBLE_EQ(lens.focal_power().value(), 0.5);
  now = 0.0041;
  EXPECT_DOUBLE_EQ(lens.focal_power().value(), 2.0);

  response.model = LensResponseModel::first_order;
  response.tau_ms = 1;
  now = 0;
  SimulatedLens lagging(
      response, [&] { return now; }, 0.0);
  ASSERT_TRUE(lagging.set_focal_power(1.0));
  now = 0.005;  // one time constant after the dead time
  EXPECT_NEAR(lagging.focal_power().value(), 1 - std::exp(-1.0), 5e-3);  // 10 us steps
  now = 0.020;
  EXPECT_NEAR(lagging.focal_power().value(), 1.0, 1e-6);
  ASSERT_TRUE(lagging.set_current(100));
  now = 0.040;
  EXPECT_NEAR(lagging.current().value(), 100, 1e-3);
}

}  // namespace
}  // namespace mrfs::rig
