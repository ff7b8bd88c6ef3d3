// Aravis's fake GigE Vision camera, served from this process on 127.0.0.1 (GVCP port 3956, so
// one per host at a time): a real GigE Vision control channel and stream over loopback, whose
// images come from a fill pattern instead of a sensor. The camera twin that `mrfs bench capture`
// and the tests drive the AravisCamera source with.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "engine/core/result.h"

namespace mrfs::rig {

class FakeGigECamera {
 public:
  // Writes one 8-bit image (width * height bytes: Mono8, or the BayerRG8 mosaic when the camera
  // is set to it) for the frame with this id.
  using Pattern = std::function<void(uint64_t frame_id, int width, int height, uint8_t* pixels)>;

  // serial: the camera's serial number; its device id is "Aravis-Fake-<serial>".
  static core::Result<std::unique_ptr<FakeGigECamera>> start(const std::string& serial,
                                                             Pattern pattern = {});
  ~FakeGigECamera();

  std::string device_id() const { return "Aravis-Fake-" + serial_; }
  // Frequency of the simulated hardware trigger line (when the camera is in trigger mode).
  void set_trigger_frequency(double hz);

 private:
  struct State;
  FakeGigECamera(std::string serial, std::unique_ptr<State> state);
  std::string serial_;
  std::unique_ptr<State> state_;
};

}  // namespace mrfs::rig
