// A capture source on its own thread: frames are pulled as they arrive, fitted to the
// processing size, grouped into focal stacks by the lens schedule, and each complete stack is
// put into a bounded queue. When the loop is slower than the camera, the oldest waiting stack
// gives way to the newest: memory stays bounded however long the loop runs, the loop always
// gets the newest complete stack, and every stack that gave way is counted.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "engine/core/result.h"
#include "runtime/pipeline/capture_sources.h"
#include "runtime/rig/stack_assembler.h"

namespace mrfs::pipeline {

struct CapturedStack {
  rig::AssembledStack stack;  // frames at the processing size, in schedule order
  int64_t completed_ns = 0;   // steady clock: when its last frame had arrived
  double capture_ms = 0;      // thread time on its frames (waiting for, reading or rendering,
                              // and fitting them)
};

class CaptureThread {
 public:
  // free_running: the source keeps its own time (a camera, or a recording or synthetic scene
  // played at the pace of its timestamps): it is read continuously and the newest stack wins.
  // Otherwise the source waits for the loop (unpaced playback and synthetic scenes): the thread
  // captures the next stack while the loop works on the last one, and then waits for room,
  // so no stack is made only to be dropped.
  CaptureThread(OpenedSource source, int width, int height, bool free_running = true,
                size_t capacity = 2);
  ~CaptureThread();  // stops the thread
  CaptureThread(const CaptureThread&) = delete;
  CaptureThread& operator=(const CaptureThread&) = delete;

  // threaded = false: no thread; take_newest captures the next stack itself, on the caller's
  // thread (the serial baseline `mrfs bench run` compares the pipelined loop with).
  core::Status start(bool threaded = true);
  void stop();

  // The newest complete stack, waiting at most `timeout`; older waiting stacks are dropped and
  // counted. Nothing when none came in time or the source has ended (finished()).
  std::optional<CapturedStack> take_newest(std::chrono::milliseconds timeout);

  uint64_t dropped_stacks() const { return dropped_.load(); }  // gave way to newer ones
  uint64_t incomplete_stacks() const;  // the assembler lost a frame of them
  uint64_t stacks() const { return stacks_.load(); }            // complete stacks captured
  // The source ended (a recording that does not loop) or failed; error() says which.
  bool finished() const { return finished_.load(); }
  std::optional<core::Error> error() const;
  std::string describe() const { return source_.source->describe(); }
  const OpenedSource& source() const { return source_; }

 private:
  void loop();
  std::optional<CapturedStack> capture_stack(const std::atomic<bool>& running);
  void push(CapturedStack stack);

  OpenedSource source_;
  int width_, height_;
  bool free_running_;
  size_t capacity_;
  rig::StackAssembler assembler_;
  std::thread thread_;
  bool threaded_ = true;
  std::string last_error_;  // the camera's last error, said once
  std::atomic<bool> running_{false};
  std::atomic<bool> finished_{false};
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> stacks_{0};
  std::atomic<uint64_t> incomplete_{0};
  mutable std::mutex mutex_;
  std::condition_variable ready_;  // a stack was queued, or the source ended
  std::condition_variable taken_;  // the loop took the queued stacks
  std::deque<CapturedStack> queue_;
  std::optional<core::Error> error_;
};

}  // namespace mrfs::pipeline
