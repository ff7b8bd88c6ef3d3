#include "runtime/pipeline/capture_thread.h"

#include "engine/core/log.h"
#include "runtime/pipeline/mixing.h"
#include "runtime/rig/playback_source.h"

namespace mrfs::pipeline {

namespace {
int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

CaptureThread::CaptureThread(OpenedSource source, int width, int height, bool free_running,
                             size_t capacity)
    : source_(std::move(source)),
      width_(width),
      height_(height),
      free_running_(free_running),
      capacity_(free_running ? std::max<size_t>(capacity, 1) : 1),
      assembler_(source_.schedule, 1) {}

CaptureThread::~CaptureThread() { stop(); }

core::Status CaptureThread::start(bool threaded) {
  if (auto s = source_.source->start(); !s) return s;
  threaded_ = threaded;
  running_ = true;
  if (threaded_) thread_ = std::thread([this] { loop(); });
  return core::ok_status();
}

void CaptureThread::stop() {
  running_ = false;
  taken_.notify_all();
  if (thread_.joinable()) thread_.join();
  source_.source->stop();
}

uint64_t CaptureThread::incomplete_stacks() const { return incomplete_.load(); }

std::optional<core::Error> CaptureThread::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

void CaptureThread::push(CapturedStack stack) {
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= capacity_) {
      queue_.pop_front();
      ++dropped_;
    }
    queue_.push_back(std::move(stack));
  }
  ready_.notify_one();
}

// Pulls frames until one completes a stack (returned), the source ends or fails (finished_
// set), or `running` turns false.
std::optional<CapturedStack> CaptureThread::capture_stack(const std::atomic<bool>& running) {
  double spent_ms = 0;  // on the frames of the stack being assembled
  while (running) {
    const auto start = std::chrono::steady_clock::now();
    auto f = source_.source->next_frame(std::chrono::milliseconds(100));
    if (!f) {
      // A camera reconnects by itself: say what happened once and keep pulling. A recording
      // or a synthetic scene that fails does not get better by waiting.
      if (source_.source->describe().rfind("aravis:", 0) == 0) {
        if (f.error().message != last_error_) core::log_warning(f.error().message);
        last_error_ = f.error().message;
        continue;
      }
      std::lock_guard lock(mutex_);
      error_ = f.error();
      finished_ = true;
      return std::nullopt;
    }
    if (!f.value()) {
      // No frame in time: a recording that does not loop may have ended.
      if (auto* p = dynamic_cast<rig::PlaybackSource*>(source_.source.get()); p && p->finished()) {
        finished_ = true;
        return std::nullopt;
      }
      continue;
    }
    rig::Frame frame = std::move(*f.value());
    frame.image = image::resize_cover_rgb(frame.image, width_, height_);
    if (!frame.depth_m.empty()) frame.depth_m = fit_depth(frame.depth_m, width_, height_);
    spent_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                    .count();
    auto stack = assembler_.push(std::move(frame));
    incomplete_ = assembler_.dropped_stacks();
    if (stack) {
      ++stacks_;
      return CapturedStack{std::move(*stack), steady_ns(), spent_ms};
    }
  }
  return std::nullopt;
}

void CaptureThread::loop() {
  while (running_ && !finished_) {
    if (!free_running_) {  // one stack ahead of the loop, no more
      std::unique_lock lock(mutex_);
      taken_.wait(lock, [&] { return queue_.empty() || !running_; });
      if (!running_) break;
    }
    auto stack = capture_stack(running_);
    if (stack) push(std::move(*stack));
  }
  finished_ = true;
  ready_.notify_all();
}

std::optional<CapturedStack> CaptureThread::take_newest(std::chrono::milliseconds timeout) {
  if (!threaded_) {
    const std::atomic<bool> always{true};
    return finished_ ? std::nullopt : capture_stack(always);
  }
  std::unique_lock lock(mutex_);
  ready_.wait_for(lock, timeout, [&] { return !queue_.empty() || finished_.load(); });
  if (queue_.empty()) return std::nullopt;
  CapturedStack newest = std::move(queue_.back());
  dropped_ += queue_.size() - 1;
  queue_.clear();
  lock.unlock();
  taken_.notify_one();
  return newest;
}

}  // namespace mrfs::pipeline
