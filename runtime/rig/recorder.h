// Recording frames into a capture folder (capture_folder.h) as they arrive: each frame's EXR is
// written whole (to a temporary file, then renamed) before capture.json, itself rewritten
// atomically, lists it. A recording cut off at any point is a valid capture of the frames
// listed so far, and playback reads it as such.
#pragma once

#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <mutex>
#include <thread>

#include "engine/core/result.h"
#include "runtime/rig/capture_folder.h"
#include "runtime/rig/capture_source.h"

namespace mrfs::rig {

class CaptureRecorder {
 public:
  // Starts a recording in `folder` (created; one that already holds a capture is refused, so a
  // recording never overwrites another). `header` gives source, stack size, schedule and
  // source details; its frames must be empty.
  static core::Result<CaptureRecorder> create(const std::filesystem::path& folder, Capture header);

  // Appends a complete frame (linear RGB or RGBA); its size must match the first frame's.
  core::Status append(const Frame& frame);
  // Lists a ground-truth stack already written into the folder (relative file name).
  core::Status add_ground_truth(const GroundTruthStack& stack);

  const Capture& capture() const { return capture_; }

 private:
  explicit CaptureRecorder(Capture c) : capture_(std::move(c)) {}
  Capture capture_;
};

// Frames from the camera to the disk through a bounded queue, written on a thread of its own:
// the camera is never held up by the disk, and when the disk falls more than `capacity` frames
// behind, the frames that do not fit are dropped and counted, never silently. The first write
// error (disk full) stops the writing; the frames written before it stay listed.
class RecordingQueue {
 public:
  // Run on the writer thread after its frame is appended (a synthetic capture's ground truth).
  using AfterWrite = std::function<core::Status(CaptureRecorder&)>;

  RecordingQueue(CaptureRecorder& recorder, size_t capacity);
  ~RecordingQueue();  // waits for the queued frames (finish())
  RecordingQueue(const RecordingQueue&) = delete;
  RecordingQueue& operator=(const RecordingQueue&) = delete;

  // Queues a frame. When the queue is full the frame is dropped (false), unless `wait_if_full`
  // (a source that can wait, as a synthetic one); also false once writing has failed.
  bool push(Frame frame, AfterWrite after = {}, bool wait_if_full = false);
  // Waits until every queued frame is written and stops the writer; its first error, if any.
  core::Status finish();
  // The first write error so far (the source should stop), if any.
  std::optional<core::Error> error() const;

  uint64_t written() const;
  uint64_t dropped() const;    // frames the full queue had no room for
  size_t deepest() const;      // the most frames that waited at once

  // Holds the writer before its next frame until release(): lets a test fill the queue.
  void hold();
  void release();

 private:
  struct Item {
    Frame frame;
    AfterWrite after;
  };
  void write_loop();

  CaptureRecorder& recorder_;
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Item> items_;
  bool stopping_ = false, held_ = false;
  std::optional<core::Error> error_;
  uint64_t written_ = 0, dropped_ = 0;
  size_t deepest_ = 0;
  std::thread writer_;
};

}  // namespace mrfs::rig
