#include "runtime/rig/aravis_camera.h"

#include <arv.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "engine/core/log.h"

namespace mrfs::rig {

using core::make_error;

const char* pixel_format_name(PixelFormat f) {
  switch (f) {
    case PixelFormat::mono8:
      return "Mono8";
    case PixelFormat::mono16:
      return "Mono16";
    case PixelFormat::bayer_rg8:
      return "BayerRG8";
    case PixelFormat::rgb8:
      return "RGB8";
  }
  return "Mono8";
}

core::Result<PixelFormat> parse_pixel_format(const std::string& name) {
  for (PixelFormat f :
       {PixelFormat::mono8, PixelFormat::mono16, PixelFormat::bayer_rg8, PixelFormat::rgb8})
    if (name == pixel_format_name(f)) return f;
  return make_error("pixel format '" + name + "': not Mono8, Mono16, BayerRG8 or RGB8");
}

const char* frame_status_name(FrameStatus s) {
  switch (s) {
    case FrameStatus::complete:
      return "complete";
    case FrameStatus::incomplete:
      return "incomplete";
    case FrameStatus::timed_out:
      return "timed_out";
  }
  return "complete";
}

namespace {

size_t bytes_per_pixel(PixelFormat f) {
  return f == PixelFormat::mono16 ? 2 : f == PixelFormat::rgb8 ? 3 : 1;
}

std::optional<PixelFormat> from_arv(ArvPixelFormat f) {
  switch (f) {
    case ARV_PIXEL_FORMAT_MONO_8:
      return PixelFormat::mono8;
    case ARV_PIXEL_FORMAT_MONO_16:
      return PixelFormat::mono16;
    case ARV_PIXEL_FORMAT_BAYER_RG_8:
      return PixelFormat::bayer_rg8;
    case ARV_PIXEL_FORMAT_RGB_8_PACKED:
      return PixelFormat::rgb8;
    default:
      return std::nullopt;
  }
}

// Takes ownership of a GError and returns its message.
std::string take_message(GError* error) {
  std::string m = error && error->message ? error->message : "unknown error";
  if (error) g_error_free(error);
  return m;
}

int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

core::Result<image::Image> convert_pixels(const void* data, size_t size, int width, int height,
                                          PixelFormat format) {
  const size_t needed = size_t(width) * size_t(height) * bytes_per_pixel(format);
  if (width <= 0 || height <= 0 || !data || size < needed)
    return make_error("buffer of " + std::to_string(size) + " bytes is too small for " +
                      std::to_string(width) + "x" + std::to_string(height) + " " +
                      pixel_format_name(format));
  image::Image out(width, height, 3);
  const size_t n = size_t(width) * size_t(height);
  const auto* bytes = static_cast<const uint8_t*>(data);
  switch (format) {
    // Each code as decode_sample has it (code / max, linear), so a recording reads back the same.
    case PixelFormat::mono8:
      for (size_t i = 0; i < n; ++i)
        out.pixels[3 * i] = out.pixels[3 * i + 1] = out.pixels[3 * i + 2] = bytes[i] / 255.0f;
      break;
    case PixelFormat::mono16:
      for (size_t i = 0; i < n; ++i) {
        const float v = float(bytes[2 * i] | bytes[2 * i + 1] << 8) / 65535.0f;  // little endian
        out.pixels[3 * i] = out.pixels[3 * i + 1] = out.pixels[3 * i + 2] = v;
      }
      break;
    case PixelFormat::rgb8:
      for (size_t i = 0; i < 3 * n; ++i) out.pixels[i] = bytes[i] / 255.0f;
      break;
    case PixelFormat::bayer_rg8: {
      // GenICam BayerRG8 starts R G / G B; OpenCV names Bayer patterns by the second row's
      // second and third pixels, so the same layout is its "BG" pattern.
      const cv::Mat raw(height, width, CV_8UC1, const_cast<uint8_t*>(bytes));
      cv::Mat rgb;
      cv::cvtColor(raw, rgb, cv::COLOR_BayerBG2RGB);
      for (size_t i = 0; i < 3 * n; ++i) out.pixels[i] = rgb.data[i] / 255.0f;
      break;
    }
  }
  return out;
}

struct AravisCamera::State {
  AravisOptions options;
  std::string id;  // the id it was opened by (reconnects reopen it)
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  gulong lost_handler = 0;
  std::atomic<bool> control_lost{false};
  std::optional<CaptureConfig> config;
  bool acquiring = false;
  int width = 0, height = 0;
  PixelFormat format = PixelFormat::mono8;
  size_t payload = 0;  // bytes per buffer of the current stream
  StreamStatistics stats;
  uint64_t past_missing = 0, past_resent = 0;  // counters of streams before a reconnect
  std::optional<uint64_t> first_frame_id, last_frame_id;
  uint64_t id_wraps = 0;  // GigE Vision 1.x block ids are 16 bits and wrap from 65535 to 1

  // The device's frame id made monotonic: an id far below the last one has wrapped.
  uint64_t unwrap(uint64_t raw) {
    if (last_frame_id && raw <= 0xffff && raw + id_wraps * 0xffff + 0x8000 < *last_frame_id)
      ++id_wraps;
    return raw + id_wraps * 0xffff;
  }
  // A camera that was restarted (reconnected) counts its frames and time from zero again; what
  // it hands out continues from where the last stream stopped, so that sequence numbers and
  // device times never go back within a start() (a recording depends on it).
  std::optional<uint64_t> sequence_base;  // sequence of the stream's first frame
  std::optional<uint64_t> last_sequence;
  std::optional<int64_t> last_device_ns;
  int64_t last_delivered_host_ns = 0;
  int64_t device_time_offset_ns = 0;
  bool rebase_time = false;  // set by a reconnect: the next frame's time may have restarted

  uint64_t sequence_of(uint64_t frame_id) {
    if (!sequence_base) sequence_base = frame_id;  // the first stream: the device's own counter
    // (a late buffer from before the stream's first frame counts as its first)
    last_sequence = *sequence_base + (frame_id > *first_frame_id ? frame_id - *first_frame_id : 0);
    return *last_sequence;
  }

  int64_t device_time_of(int64_t raw_ns) {
    if (rebase_time && last_device_ns && raw_ns + device_time_offset_ns <= *last_device_ns)
      device_time_offset_ns = *last_device_ns + (now() - last_delivered_host_ns) - raw_ns;
    rebase_time = false;
    last_device_ns = raw_ns + device_time_offset_ns;
    last_delivered_host_ns = now();
    return *last_device_ns;
  }

  int64_t last_frame_ns = 0;
  int64_t next_attempt_ns = 0;
  std::chrono::milliseconds backoff{0};
  int attempts = 0;

  ~State() { close(); }

  std::string where() const { return "aravis:" + id; }

  static void on_control_lost(ArvDevice*, gpointer self) {
    static_cast<State*>(self)->control_lost = true;
  }

  core::Status open_camera() {
    GError* error = nullptr;
    camera = arv_camera_new(id.empty() ? nullptr : id.c_str(), &error);
    if (!camera) return make_error(where() + ": cannot open: " + take_message(error));
    if (id.empty()) {
      const char* got = arv_camera_get_device_id(camera, nullptr);
      id = got ? got : "";
    }
    lost_handler = g_signal_connect(arv_camera_get_device(camera), "control-lost",
                                    G_CALLBACK(on_control_lost), this);
    control_lost = false;
    return core::ok_status();
  }

  void close_stream() {
    if (camera && acquiring) arv_camera_stop_acquisition(camera, nullptr);
    acquiring = false;
    if (stream) {
      past_missing += arv_stream_get_info_uint64_by_name(stream, "n_missing_packets");
      past_resent += arv_stream_get_info_uint64_by_name(stream, "n_resent_packets");
      g_object_unref(stream);
      stream = nullptr;
    }
  }

  void close() {
    close_stream();
    if (camera) {
      if (lost_handler) g_signal_handler_disconnect(arv_camera_get_device(camera), lost_handler);
      lost_handler = 0;
      g_object_unref(camera);
      camera = nullptr;
    }
  }

  // Applies one setting; the message names the GenICam feature.
  template <typename F>
  core::Status apply(const char* feature, F&& set) {
    GError* error = nullptr;
    set(&error);
    if (error) return make_error(where() + ": " + feature + ": " + take_message(error));
    return core::ok_status();
  }

  core::Status apply_config(const CaptureConfig& c) {
    if (c.width > 0 && c.height > 0) {
      if (auto s = apply("Region",
                         [&](GError** e) {
                           arv_camera_set_region(camera, c.offset_x, c.offset_y, c.width, c.height,
                                                 e);
                         });
          !s)
        return s;
    }
    if (auto s = apply("PixelFormat",
                       [&](GError** e) {
                         arv_camera_set_pixel_format_from_string(
                             camera, pixel_format_name(c.pixel_format), e);
                       });
        !s)
      return s;
    if (auto s = apply(
            "ExposureTime",
            [&](GError** e) { arv_camera_set_exposure_time(camera, c.exposure_ms * 1e3, e); });
        !s)
      return s;
    if (auto s = apply("Gain", [&](GError** e) { arv_camera_set_gain(camera, c.gain_db, e); }); !s)
      return s;
    if (c.trigger == TriggerMode::hardware) {
      if (auto s =
              apply("TriggerSource",
                    [&](GError** e) { arv_camera_set_trigger(camera, c.trigger_line.c_str(), e); });
          !s)
        return s;
    } else {
      if (auto s = apply("TriggerMode", [&](GError** e) { arv_camera_clear_triggers(camera, e); });
          !s)
        return s;
      if (auto s =
              apply("AcquisitionFrameRate",
                    [&](GError** e) { arv_camera_set_frame_rate(camera, c.frame_rate_hz, e); });
          !s)
        return s;
    }
    gint x, y, w, h;
    GError* error = nullptr;
    arv_camera_get_region(camera, &x, &y, &w, &h, &error);
    if (error) return make_error(where() + ": Region: " + take_message(error));
    width = w;
    height = h;
    format = c.pixel_format;
    return core::ok_status();
  }

  // Aravis reads GigE Vision streams through a packet socket by default, which receives
  // nothing on the loopback interface (the fake cameras); those use a plain UDP socket.
  void choose_stream_socket() {
    if (!ARV_IS_GV_DEVICE(arv_camera_get_device(camera))) return;
    ArvGvDevice* gv = ARV_GV_DEVICE(arv_camera_get_device(camera));
    GSocketAddress* address = arv_gv_device_get_device_address(gv);
    GInetAddress* inet =
        address ? g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(address)) : nullptr;
    if (inet && g_inet_address_get_is_loopback(inet)) {
      arv_gv_device_set_stream_options(gv, ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
      // Loopback has no 1500-byte MTU: large packets keep a full-size frame (440 packets of
      // 1400 bytes at 1024x602) from overflowing the socket buffer.
      arv_camera_gv_set_packet_size(camera, 16404, nullptr);
    }
  }

  core::Status start_stream() {
    GError* error = nullptr;
    choose_stream_socket();
    stream = arv_camera_create_stream(camera, nullptr, nullptr, &error);
    if (!stream) return make_error(where() + ": cannot create the stream: " + take_message(error));
    if (ARV_IS_GV_STREAM(stream))  // a socket buffer sized for whole frames
      g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, nullptr);
    const guint payload = arv_camera_get_payload(camera, &error);
    if (error) return make_error(where() + ": PayloadSize: " + take_message(error));
    this->payload = payload;
    for (int i = 0; i < options.buffer_count; ++i)
      arv_stream_push_buffer(stream, arv_buffer_new_allocate(payload));
    arv_camera_set_acquisition_mode(camera, ARV_ACQUISITION_MODE_CONTINUOUS, nullptr);
    arv_camera_start_acquisition(camera, &error);
    if (error) return make_error(where() + ": AcquisitionStart: " + take_message(error));
    acquiring = true;
    last_frame_ns = now();
    return core::ok_status();
  }

  int64_t now() const { return options.now_ns ? options.now_ns() : steady_now_ns(); }

  // A stall: no frames for a while. A camera that still answers a register read is just slow
  // (or waiting for triggers); one that does not has been lost.
  void probe_if_stalled() {
    if (now() - last_frame_ns < int64_t(options.stall.count()) * 1000000) return;
    GError* error = nullptr;
    arv_camera_get_exposure_time(camera, &error);
    if (error) {
      core::log_warning(where() + ": no frames and no answer: " + take_message(error));
      control_lost = true;
    }
    last_frame_ns = now();
  }

  // One reconnection attempt when the backoff allows; an error while the camera is away.
  core::Result<bool> try_reconnect() {
    const int64_t t = now();
    if (t < next_attempt_ns)
      return make_error(where() + ": control lost; reconnecting (attempt " +
                        std::to_string(attempts + 1) + " in " +
                        std::to_string((next_attempt_ns - t) / 1000000) + " ms)");
    close();
    ++attempts;
    core::Status s = open_camera();
    if (s && config) s = apply_config(*config);
    if (s && acquiring_wanted) s = start_stream();
    if (!s) {
      close();
      backoff = std::min(options.reconnect_max,
                         backoff.count() == 0 ? options.reconnect_first : backoff * 2);
      next_attempt_ns = now() + int64_t(backoff.count()) * 1000000;
      return make_error(where() + ": control lost; reconnect attempt " + std::to_string(attempts) +
                        " failed (" + s.error().message + "); next in " +
                        std::to_string(backoff.count()) + " ms");
    }
    core::log_info(where() + ": reconnected after " + std::to_string(attempts) + " attempt(s)");
    ++stats.reconnects;
    attempts = 0;
    backoff = std::chrono::milliseconds(0);
    first_frame_id.reset();
    last_frame_id.reset();
    id_wraps = 0;
    if (last_sequence) sequence_base = *last_sequence + 1;
    rebase_time = true;
    return true;
  }

  bool acquiring_wanted = false;
};

std::vector<std::string> discover_cameras() {
  arv_update_device_list();
  std::vector<std::string> ids;
  for (unsigned i = 0; i < arv_get_n_devices(); ++i)
    if (const char* id = arv_get_device_id(i)) ids.push_back(id);
  return ids;
}

core::Result<std::unique_ptr<AravisCamera>> AravisCamera::open(AravisOptions options) {
  if (options.buffer_count < 2 || options.buffer_count > 256)
    return make_error("aravis: buffer_count must lie in [2, 256]");
  if (options.schedule)
    if (auto v = validate(*options.schedule); !v) return v.error();
  auto state = std::make_unique<State>();
  state->id = options.device_id;
  state->options = std::move(options);
  if (auto s = state->open_camera(); !s) {
    std::string found;
    for (const std::string& id : discover_cameras()) found += (found.empty() ? "" : ", ") + id;
    return make_error(s.error().message + " (cameras found: " + (found.empty() ? "none" : found) +
                      ")");
  }
  return std::unique_ptr<AravisCamera>(new AravisCamera(std::move(state)));
}

AravisCamera::AravisCamera(std::unique_ptr<State> state) : state_(std::move(state)) {}
AravisCamera::~AravisCamera() = default;

std::string AravisCamera::describe() const {
  return state_->where();
}
int AravisCamera::width() const {
  return state_->width;
}
int AravisCamera::height() const {
  return state_->height;
}

core::Result<std::string> AravisCamera::feature(const std::string& name) {
  State& s = *state_;
  if (!s.camera) return make_error(s.where() + ": control lost; reconnecting");
  ArvGcNode* node = arv_device_get_feature(arv_camera_get_device(s.camera), name.c_str());
  if (!node || !ARV_IS_GC_FEATURE_NODE(node))
    return make_error(s.where() + ": no feature '" + name + "'");
  GError* error = nullptr;
  const char* value = arv_gc_feature_node_get_value_as_string(ARV_GC_FEATURE_NODE(node), &error);
  if (error) return make_error(s.where() + ": " + name + ": " + take_message(error));
  return std::string(value ? value : "");
}

core::Status AravisCamera::configure(const CaptureConfig& config) {
  State& s = *state_;
  if (s.acquiring) return make_error(s.where() + ": configure while streaming; stop first");
  if (!(config.exposure_ms > 0) || !(config.frame_rate_hz > 0))
    return make_error(s.where() + ": exposure and frame rate must be positive");
  if (!s.camera) return make_error(s.where() + ": control lost; reconnecting");
  if (auto st = s.apply_config(config); !st) return st;
  s.config = config;
  return core::ok_status();
}

core::Status AravisCamera::start() {
  State& s = *state_;
  if (s.acquiring) return core::ok_status();
  if (!s.camera) return make_error(s.where() + ": control lost; reconnecting");
  if (!s.config)
    if (auto st = configure(CaptureConfig{}); !st) return st;
  s.stats = {};
  s.past_missing = s.past_resent = 0;
  s.first_frame_id.reset();
  s.last_frame_id.reset();
  s.id_wraps = 0;
  s.sequence_base.reset();
  s.last_sequence.reset();
  s.last_device_ns.reset();
  s.device_time_offset_ns = 0;
  s.acquiring_wanted = true;
  return s.start_stream();
}

void AravisCamera::stop() {
  State& s = *state_;
  s.acquiring_wanted = false;
  s.close_stream();
}

core::Result<std::optional<Frame>> AravisCamera::next_frame(std::chrono::milliseconds timeout) {
  State& s = *state_;
  if (!s.acquiring_wanted) return make_error(s.where() + ": next_frame before start");
  if (s.control_lost || !s.camera) {
    auto r = s.try_reconnect();
    if (!r) return r.error();
  }
  ArvBuffer* buffer = arv_stream_timeout_pop_buffer(s.stream, guint64(timeout.count()) * 1000);
  if (!buffer) {
    s.probe_if_stalled();
    if (s.control_lost) return make_error(s.where() + ": control lost (no answer); reconnecting");
    return std::optional<Frame>{};
  }
  s.last_frame_ns = s.now();
  const ArvBufferStatus status = arv_buffer_get_status(buffer);
  const uint64_t frame_id = s.unwrap(arv_buffer_get_frame_id(buffer));
  std::optional<Frame> out;
  if (s.last_frame_id && frame_id > *s.last_frame_id + 1)
    s.stats.dropped += frame_id - *s.last_frame_id - 1;
  if (!s.last_frame_id || frame_id > *s.last_frame_id) s.last_frame_id = frame_id;
  if (!s.first_frame_id) s.first_frame_id = frame_id;
  // Incomplete frames are handed out too, marked, so the consumer decides (the recorder skips
  // them); buffers without an image (aborted, wrong size) only count as failed.
  FrameStatus frame_status = FrameStatus::complete;
  if (status == ARV_BUFFER_STATUS_TIMEOUT) {
    ++s.stats.timed_out;
    frame_status = FrameStatus::timed_out;
  } else if (status == ARV_BUFFER_STATUS_MISSING_PACKETS) {
    ++s.stats.failed;
    frame_status = FrameStatus::incomplete;
  } else if (status != ARV_BUFFER_STATUS_SUCCESS) {
    ++s.stats.failed;
    arv_stream_push_buffer(s.stream, buffer);
    return out;
  }
  Frame f;
  f.sequence = s.sequence_of(frame_id);
  f.status = frame_status;
  f.device_time_ns = s.device_time_of(int64_t(arv_buffer_get_timestamp(buffer)));
  f.host_time_ns = s.last_frame_ns;
  f.exposure_ms = s.config ? s.config->exposure_ms : 0;
  const uint64_t index = frame_id - *s.first_frame_id;
  f.focus_D = s.options.schedule ? frame_focus_D(*s.options.schedule, index) : std::nan("");
  size_t size = 0;
  const void* data = arv_buffer_get_data(buffer, &size);
  // An incomplete buffer may lack its leader (the image description): it is ours, of payload
  // size, in the configured format.
  std::optional<PixelFormat> format = s.format;
  int width = s.width, height = s.height;
  if (frame_status == FrameStatus::complete) {
    format = from_arv(arv_buffer_get_image_pixel_format(buffer));
    width = arv_buffer_get_image_width(buffer);
    height = arv_buffer_get_image_height(buffer);
  } else {
    size = s.payload;
  }
  auto img = format ? convert_pixels(data, size, width, height, *format)
                    : core::Result<image::Image>(make_error("unsupported pixel format"));
  if (img) {
    f.image = std::move(img.value());
    // Camera codes are linear light (no transfer function in GenICam Mono/RGB/Bayer formats).
    f.samples = {*format == PixelFormat::mono16 ? 16 : 8, image::Transfer::linear};
    if (frame_status == FrameStatus::complete) ++s.stats.completed;
    out = std::move(f);
  } else {
    core::log_warning(s.where() + ": frame " + std::to_string(frame_id) + ": " +
                      img.error().message);
    if (frame_status == FrameStatus::complete) ++s.stats.failed;
  }
  arv_stream_push_buffer(s.stream, buffer);
  return out;
}

StreamStatistics AravisCamera::statistics() const {
  const State& s = *state_;
  StreamStatistics out = s.stats;
  out.missing_packets = s.past_missing;
  out.resent_packets = s.past_resent;
  if (s.stream) {
    out.missing_packets += arv_stream_get_info_uint64_by_name(s.stream, "n_missing_packets");
    out.resent_packets += arv_stream_get_info_uint64_by_name(s.stream, "n_resent_packets");
    guint64 completed = 0, failures = 0, underruns = 0;
    arv_stream_get_statistics(s.stream, &completed, &failures, &underruns);
    out.dropped += underruns;  // frames that arrived with no free buffer in the pool
  }
  return out;
}

}  // namespace mrfs::rig
