// Recorded captures on disk: a folder with capture.json (per frame: file, focus distance,
// timestamp, exposure, sequence number; the resolution; the samples' bit depth and transfer
// function) and the frames as EXR. Frames of an 8- or 16-bit source hold its integer codes
// (8-bit in half channels, 16-bit in unsigned int ones, grey as one Y channel, PIZ compressed:
// lossless, and a quarter of the float frame's bytes for the keyboard sweep); frames of a float
// source (a synthetic capture) hold linear floats.
// Captures written before "samples" existed are float and read as before.
//
//   {"format": "mrfs.capture", "version": 1, "width": 1024, "height": 576,
//    "samples": {"bits": 8, "transfer": "srgb"},
//    "frames": [{"file": "frame_0000.exr", "sequence": 0, "focus_D": 4.0,
//                "timestamp_ns": 0, "exposure_ms": 10.0}, ...]}
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/image/image.h"
#include "engine/image/exr_io.h"
#include "engine/image/samples.h"

namespace mrfs::rig {

inline constexpr int capture_format_version = 1;

struct CaptureFrame {
  std::string file;  // relative to the capture folder
  uint64_t sequence = 0;
  double focus_D = 0;
  int64_t timestamp_ns = 0;
  double exposure_ms = 0;
  std::string source_file;  // the still it was imported from (empty when recorded)
};

// The ground truth of a synthetic capture: stack k's focal images all rendered at one instant
// (a multi-part EXR, focus_D per part), for the motion-compensation evaluation.
struct GroundTruthStack {
  std::string file;          // relative to the capture folder
  uint64_t first_frame = 0;  // index into frames of the stack's first image
  int64_t timestamp_ns = 0;  // the instant it shows
};

struct Capture {
  std::filesystem::path folder;
  int width = 0;
  int height = 0;
  image::SampleEncoding samples;  // what the source delivered; how the frames are stored
  std::vector<CaptureFrame> frames;
  // Optional (written by mrfs record): where the frames came from, focal images per stack,
  // the lens schedule as JSON text, free-form source details as a JSON object text, and the
  // ground truth of a synthetic capture.
  std::string source;
  size_t stack_size = 0;
  std::string schedule_json;
  std::string source_info_json;
  std::vector<GroundTruthStack> ground_truth;
};

// Writes capture.json for `capture` into capture.folder, atomically. Frames listed must have
// their files in place already: a reader never sees a listed frame that is not whole.
core::Status write_capture_metadata(const Capture& capture);

// Reads and validates capture.json (every frame file must exist inside the folder).
core::Result<Capture> load_capture(const std::filesystem::path& folder);

// Writes the file of `frame` into the capture folder (atomically): the image's R, G, B (and A)
// at capture.samples, and `depth_m` (may be empty) as a float Z channel. Integer samples are
// stored as the codes they decode from, so reading gives back the same floats.
core::Status write_capture_frame(const Capture& capture, const CaptureFrame& frame,
                                 const image::Image& image, const image::Image& depth_m,
                                 const image::ExrAttributes& attributes);

// Reads frame i as linear RGBA, checking its size against the metadata.
core::Result<image::Image> read_capture_frame(const Capture& capture, size_t index);

// The depth channel (Z, metres; +inf or 0 where unknown) stored with frame i, as one channel;
// an empty image if the frame has none. NaN or negative depths are errors naming the pixel.
core::Result<image::Image> read_capture_depth(const Capture& capture, size_t index);

// The order the stills of a sweep are taken in.
enum class ImportOrder {
  natural,  // by name, with runs of digits compared as numbers: image2 before image10
  name,     // by name, character by character
  list,     // as ImportOptions::list_file names them, one file a line
};

// Whether a comes before b in natural order (digit runs compared as numbers, then by name).
bool natural_less(const std::string& a, const std::string& b);

struct ImportOptions {
  double near_D = 0;  // focus of the first image (in the import order)
  double far_D = 0;   // focus of the last image; the others evenly spaced in diopters
  double fps = 30.0;  // frame rate the timestamps are derived from
  double exposure_ms = 10.0;
  ImportOrder order = ImportOrder::natural;
  std::filesystem::path list_file;  // ImportOrder::list: names relative to the stills folder
};

// Imports a folder of still images of a focal sweep (PNG or JPEG, in options.order) into a
// capture folder at `out`. The folder is built beside `out` and renamed into place, so a
// failed import leaves any earlier capture there untouched. Reports progress per frame.
core::Result<Capture> import_stills(const std::filesystem::path& stills,
                                    const std::filesystem::path& out, const ImportOptions& options);

}  // namespace mrfs::rig
