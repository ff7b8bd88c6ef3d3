#include "runtime/display/pupil_network.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <msgpack.h>
#include <zmq.hpp>

#include "engine/core/log.h"
#include "engine/core/numbers.h"

namespace mrfs::display {
using core::make_error;

namespace {
int64_t local_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// ---- reading a msgpack gaze datum ----

std::optional<double> as_number(const msgpack_object& o) {
  switch (o.type) {
    case MSGPACK_OBJECT_FLOAT32:
    case MSGPACK_OBJECT_FLOAT64:
      return std::isfinite(o.via.f64) ? std::optional<double>(o.via.f64) : std::nullopt;
    case MSGPACK_OBJECT_POSITIVE_INTEGER:
      return double(o.via.u64);
    case MSGPACK_OBJECT_NEGATIVE_INTEGER:
      return double(o.via.i64);
    default:
      return std::nullopt;
  }
}

// Whether a map key is `name`, or (for eye indices) the integer it spells.
bool key_is(const msgpack_object& key, const char* name) {
  if (key.type == MSGPACK_OBJECT_STR)
    return key.via.str.size == std::strlen(name) &&
           std::memcmp(key.via.str.ptr, name, key.via.str.size) == 0;
  if (key.type == MSGPACK_OBJECT_POSITIVE_INTEGER && name[0] >= '0' && name[0] <= '9' && !name[1])
    return key.via.u64 == uint64_t(name[0] - '0');
  return false;
}

const msgpack_object* find(const msgpack_object& map, const char* name) {
  if (map.type != MSGPACK_OBJECT_MAP) return nullptr;
  for (uint32_t i = 0; i < map.via.map.size; ++i)
    if (key_is(map.via.map.ptr[i].key, name)) return &map.via.map.ptr[i].val;
  return nullptr;
}

// map[eye] as three finite numbers.
bool read_vector(const msgpack_object* map, const char* eye, double out[3]) {
  const msgpack_object* v = map ? find(*map, eye) : nullptr;
  if (!v || v->type != MSGPACK_OBJECT_ARRAY || v->via.array.size != 3) return false;
  for (int i = 0; i < 3; ++i) {
    const auto n = as_number(v->via.array.ptr[i]);
    if (!n) return false;
    out[i] = *n;
  }
  return true;
}

std::string zmq_text(zmq::socket_t& socket, const std::string& request, const std::string& where,
                     int64_t* sent_ns = nullptr, int64_t* received_ns = nullptr) {
  if (sent_ns) *sent_ns = local_ns();
  socket.send(zmq::buffer(request), zmq::send_flags::none);
  zmq::message_t reply;
  if (!socket.recv(reply, zmq::recv_flags::none))
    throw std::runtime_error("Pupil Remote at " + where + " did not answer '" + request +
                             "' in time (is Pupil Capture running with Pupil Remote on?)");
  if (received_ns) *received_ns = local_ns();
  return reply.to_string();
}
}  // namespace

struct PupilNetworkTracker::Sockets {
  zmq::context_t context{1};
  zmq::socket_t subscriber{context, zmq::socket_type::sub};
};

core::Result<PupilNetworkOptions> parse_pupil_address(const std::string& address) {
  PupilNetworkOptions o;
  const size_t colon = address.rfind(':');
  o.host = address.substr(0, colon);
  if (colon != std::string::npos) {
    const std::string port = address.substr(colon + 1);
    char* end = nullptr;
    const long p = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end || p < 1 || p > 65535)
      return make_error("--gaze pupil:" + address + ": port '" + port + "' is not 1-65535");
    o.port = int(p);
  }
  if (o.host.empty()) return make_error("--gaze pupil:" + address + ": no host");
  return o;
}

PupilNetworkTracker::PupilNetworkTracker(PupilNetworkOptions options)
    : options_(std::move(options)), smoother_(options_.filter) {}

core::Result<std::unique_ptr<PupilNetworkTracker>> PupilNetworkTracker::connect(
    const PupilNetworkOptions& options) {
  std::unique_ptr<PupilNetworkTracker> t(new PupilNetworkTracker(options));
  t->sockets_ = std::make_unique<Sockets>();
  const std::string remote = "tcp://" + options.host + ":" + std::to_string(options.port);
  try {
    zmq::socket_t request(t->sockets_->context, zmq::socket_type::req);
    request.set(zmq::sockopt::linger, 0);
    request.set(zmq::sockopt::rcvtimeo, options.timeout_ms);
    request.set(zmq::sockopt::sndtimeo, options.timeout_ms);
    request.connect(remote);
    const std::string port = zmq_text(request, "SUB_PORT", remote);
    char* end = nullptr;
    const long p = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end || p < 1 || p > 65535)
      return make_error("Pupil Remote at " + remote + " answered SUB_PORT with '" + port + "'");
    t->sub_port_ = int(p);
    double best_rtt_ns = 1e300;
    for (int i = 0; i < std::max(1, options.clock_round_trips); ++i) {
      int64_t sent = 0, received = 0;
      const std::string text = zmq_text(request, "t", remote, &sent, &received);
      const double pupil_s = std::strtod(text.c_str(), &end);
      if (text.empty() || *end || !std::isfinite(pupil_s))
        return make_error("Pupil Remote at " + remote + " answered t with '" + text + "'");
      if (double(received - sent) < best_rtt_ns) {
        best_rtt_ns = double(received - sent);
        t->stats_.clock_offset_s = pupil_s - (sent + received) * 0.5e-9;
        t->stats_.round_trip_ms = best_rtt_ns * 1e-6;
      }
    }
    auto& sub = t->sockets_->subscriber;
    sub.set(zmq::sockopt::linger, 0);
    sub.set(zmq::sockopt::rcvtimeo, 50);  // so the thread sees stop_ soon
    sub.connect("tcp://" + options.host + ":" + std::to_string(t->sub_port_));
    sub.set(zmq::sockopt::subscribe, "gaze.3d.");
  } catch (const std::exception& e) {
    return make_error(std::string(e.what()).find("Pupil Remote") == 0
                          ? e.what()
                          : "Pupil Remote at " + remote + ": " + e.what());
  }
  t->receiver_ = std::thread([raw = t.get()] { raw->receive_loop(); });
  core::log_info("gaze: " + t->describe());
  return t;
}

PupilNetworkTracker::~PupilNetworkTracker() {
  stop_ = true;
  if (receiver_.joinable()) receiver_.join();
}

void PupilNetworkTracker::receive_loop() {
  auto& sub = sockets_->subscriber;
  while (!stop_) {
    try {
      zmq::message_t topic;
      if (!sub.recv(topic, zmq::recv_flags::none)) continue;  // timeout: look at stop_
      std::string payload;
      bool has_payload = false;
      while (sub.get(zmq::sockopt::rcvmore)) {  // further frames (raw data) are not used
        zmq::message_t part;
        if (!sub.recv(part, zmq::recv_flags::none)) break;
        if (!has_payload) payload = part.to_string();
        has_payload = true;
      }
      if (!has_payload) {
        std::lock_guard lock(mutex_);
        ++stats_.received;
        ++stats_.malformed;
        continue;
      }
      handle(topic.to_string(), payload);
    } catch (const zmq::error_t& e) {
      if (stop_) break;
      core::log_warning(std::string("gaze: Pupil subscription: ") + e.what());
    }
  }
}

namespace {
// Whether the bytes hold one msgpack object whose every length and count fits in what is there.
// msgpack-c allocates a container's claimed size before it reads a single element, so a few
// bytes claiming 2^32 elements would have it allocate tens of GiB (the gaze fuzzer found it):
// counts are checked against the bytes left (every element takes at least one) first.
bool plausible_msgpack(std::string_view b) {
  size_t pos = 0;
  uint64_t pending = 1;  // objects still to read
  auto big_endian = [&](size_t bytes, uint64_t& out) {
    if (b.size() - pos < bytes) return false;
    out = 0;
    for (size_t i = 0; i < bytes; ++i) out = out << 8 | uint8_t(b[pos + i]);
    pos += bytes;
    return true;
  };
  while (pending > 0) {
    if (pos >= b.size()) return false;
    const uint8_t t = uint8_t(b[pos++]);
    --pending;
    uint64_t length = 0, items = 0;
    bool ok = true;
    if (t <= 0x7f || t >= 0xe0 || t == 0xc0 || t == 0xc2 || t == 0xc3) continue;  // one byte
    if ((t & 0xf0) == 0x80) items = 2u * (t & 0x0fu);        // fixmap: keys and values
    else if ((t & 0xf0) == 0x90) items = t & 0x0fu;          // fixarray
    else if ((t & 0xe0) == 0xa0) length = t & 0x1fu;         // fixstr
    else switch (t) {
      case 0xc4: case 0xd9: ok = big_endian(1, length); break;  // bin8, str8
      case 0xc5: case 0xda: ok = big_endian(2, length); break;
      case 0xc6: case 0xdb: ok = big_endian(4, length); break;
      case 0xc7: ok = big_endian(1, length); length += 1; break;  // ext: size, type, data
      case 0xc8: ok = big_endian(2, length); length += 1; break;
      case 0xc9: ok = big_endian(4, length); length += 1; break;
      case 0xca: case 0xce: case 0xd2: length = 4; break;
      case 0xcb: case 0xcf: case 0xd3: length = 8; break;
      case 0xcc: case 0xd0: length = 1; break;
      case 0xcd: case 0xd1: length = 2; break;
      case 0xd4: length = 2; break;  // fixext 1, 2, 4, 8, 16: type and data
      case 0xd5: length = 3; break;
      case 0xd6: length = 5; break;
      case 0xd7: length = 9; break;
      case 0xd8: length = 17; break;
      case 0xdc: ok = big_endian(2, items); break;  // array16, array32
      case 0xdd: ok = big_endian(4, items); break;
      case 0xde: ok = big_endian(2, items); items *= 2; break;  // map16, map32
      case 0xdf: ok = big_endian(4, items); items *= 2; break;
      default: return false;  // 0xc1: never used
    }
    if (!ok || length > b.size() - pos) return false;
    pos += size_t(length);
    if (items > b.size() - pos) return false;
    pending += items;
  }
  return true;
}
}  // namespace

PupilGazeDatum decode_pupil_gaze(std::string_view payload) {
  // A gaze datum is a few hundred bytes; anything near a megabyte is not one.
  if (payload.size() > (1u << 20) || !plausible_msgpack(payload)) return {};
  msgpack_unpacked datum;
  msgpack_unpacked_init(&datum);
  size_t offset = 0;
  PupilGazeDatum out;
  out.map = msgpack_unpack_next(&datum, payload.data(), payload.size(), &offset) ==
                MSGPACK_UNPACK_SUCCESS &&
            datum.data.type == MSGPACK_OBJECT_MAP;
  if (out.map) {
    if (const auto* c = find(datum.data, "confidence")) out.confidence = as_number(*c);
    if (const auto* t = find(datum.data, "timestamp")) out.timestamp_s = as_number(*t);
    const msgpack_object* centres = find(datum.data, "eye_centers_3d");
    const msgpack_object* normals = find(datum.data, "gaze_normals_3d");
    std::array<double, 12> g;
    if (read_vector(centres, "0", g.data()) && read_vector(normals, "0", g.data() + 3) &&
        read_vector(centres, "1", g.data() + 6) && read_vector(normals, "1", g.data() + 9))
      out.rays = g;
  }
  msgpack_unpacked_destroy(&datum);
  return out;
}

void PupilNetworkTracker::handle(const std::string& topic, const std::string& payload) {
  const PupilGazeDatum d = decode_pupil_gaze(payload);
  const bool binocular = topic.rfind("gaze.3d.01.", 0) == 0;
  std::lock_guard lock(mutex_);
  ++stats_.received;
  const std::optional<int64_t> t_ns =
      d.timestamp_s ? core::to_int64((*d.timestamp_s - stats_.clock_offset_s) * 1e9) : std::nullopt;
  if (!d.map || !d.confidence || !d.timestamp_s || !t_ns) {
    ++stats_.malformed;
  } else if (!binocular) {
    ++stats_.monocular;
  } else if (*d.confidence < options_.filter.min_confidence) {
    ++stats_.low_confidence;
  } else if (!d.rays) {
    ++stats_.malformed;
  } else {
    const double* g = d.rays->data();
    const double vergence = vergence_from_rays_D(g, g + 3, g + 6, g + 9);
    if (latest_ && *t_ns < latest_->t_ns) return;  // out of order: older than what is shown
    latest_ = GazeSample{*t_ns, smoother_.add(*t_ns, vergence), *d.confidence};
    ++stats_.used;
  }
}

std::optional<GazeSample> PupilNetworkTracker::sample_at(int64_t t_ns) {
  std::lock_guard lock(mutex_);
  if (!latest_) return std::nullopt;
  GazeSample s = *latest_;
  s.t_ns = t_ns - std::max<int64_t>(0, local_ns() - latest_->t_ns);
  return s;
}

std::string PupilNetworkTracker::describe() const {
  char text[200];
  std::snprintf(text, sizeof text,
                "Pupil Capture at %s:%d (gaze on port %d, clock offset from a %.2f ms round trip)",
                options_.host.c_str(), options_.port, sub_port_, stats_.round_trip_ms);
  return text;
}

PupilNetworkStats PupilNetworkTracker::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace mrfs::display
