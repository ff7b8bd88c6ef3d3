#include "runtime/rig/fake_gige_camera.h"

#include <arv.h>

namespace mrfs::rig {

struct FakeGigECamera::State {
  ArvGvFakeCamera* camera = nullptr;
  Pattern pattern;
  ~State() {
    if (camera) g_object_unref(camera);
  }
  // Called from the fake camera's thread for every frame; 8-bit formats (Mono8, or a Bayer
  // mosaic the pattern lays out) only.
  static void fill(ArvBuffer* buffer, void* self, guint32, guint32, ArvPixelFormat format) {
    const State& s = *static_cast<State*>(self);
    const int w = arv_buffer_get_image_width(buffer), h = arv_buffer_get_image_height(buffer);
    size_t size = 0;  // reported as 0 inside the callback: the image size is what counts
    auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
    if (!data || w <= 0 || h <= 0 ||
        (format != ARV_PIXEL_FORMAT_MONO_8 && format != ARV_PIXEL_FORMAT_BAYER_RG_8))
      return;
    s.pattern(arv_buffer_get_frame_id(buffer), w, h, data);
  }
};

core::Result<std::unique_ptr<FakeGigECamera>> FakeGigECamera::start(const std::string& serial,
                                                                    Pattern pattern) {
  auto state = std::make_unique<State>();
  state->camera = arv_gv_fake_camera_new("127.0.0.1", serial.c_str());
  if (!state->camera || !arv_gv_fake_camera_is_running(state->camera))
    return core::make_error("fake GigE camera " + serial +
                            ": cannot serve on 127.0.0.1:3956 (is another camera there?)");
  state->pattern = std::move(pattern);
  if (state->pattern)
    arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(state->camera),
                                     &State::fill, state.get());
  return std::unique_ptr<FakeGigECamera>(new FakeGigECamera(serial, std::move(state)));
}

FakeGigECamera::FakeGigECamera(std::string serial, std::unique_ptr<State> state)
    : serial_(std::move(serial)), state_(std::move(state)) {}

FakeGigECamera::~FakeGigECamera() = default;

void FakeGigECamera::set_trigger_frequency(double hz) {
  arv_fake_camera_set_trigger_frequency(arv_gv_fake_camera_get_fake_camera(state_->camera), hz);
}

}  // namespace mrfs::rig
