// Groups the frames of a capture stream into focal stacks by the lens schedule: frame k since
// the first (by sequence number, so dropped frames keep their places) belongs to stack
// k / F at focal image focus_index(schedule, k). Sweeps alternate near-to-far and far-to-near
// (or not, SweepOrder::sawtooth); a stack is complete when all F images arrived, and a stack
// that a later frame overtakes while incomplete is dropped and counted.
//
// Alongside, a ring per focal image holds its last `history` frames: the motion compensation
// aligns each image with the previous frame of the same focus.
#pragma once

#include <deque>
#include <optional>
#include <vector>

#include "runtime/rig/capture_source.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::rig {

struct AssembledStack {
  uint64_t index = 0;         // stack number since the first frame
  std::vector<Frame> frames;  // ordered as schedule.focus_D (near to far), whatever the sweep
  std::vector<size_t> capture_order;  // indices into frames in the order they were captured
};

class StackAssembler {
 public:
  StackAssembler(LensSchedule schedule, size_t history = 2);

  // Adds a frame; returns the stack it completes, if any. Frames that are not complete
  // (FrameStatus) are ignored; they leave a gap as a dropped frame would.
  std::optional<AssembledStack> push(Frame frame);

  // The last frames of focal image i (oldest first), at most `history`.
  const std::deque<Frame>& ring(size_t focus_index) const { return rings_[focus_index]; }
  uint64_t dropped_stacks() const { return dropped_stacks_; }

 private:
  LensSchedule schedule_;
  size_t history_;
  std::optional<uint64_t> first_sequence_;
  std::optional<uint64_t> current_stack_;
  std::vector<std::optional<Frame>> pending_;
  std::vector<size_t> pending_order_;
  std::vector<std::deque<Frame>> rings_;
  uint64_t dropped_stacks_ = 0;
};

}  // namespace mrfs::rig
