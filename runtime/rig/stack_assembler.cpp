#include "runtime/rig/stack_assembler.h"

namespace mrfs::rig {

StackAssembler::StackAssembler(LensSchedule schedule, size_t history)
    : schedule_(std::move(schedule)),
      history_(std::max<size_t>(history, 1)),
      pending_(schedule_.focus_D.size()),
      rings_(schedule_.focus_D.size()) {
  MRFS_ASSERT(!schedule_.focus_D.empty(), "stack assembly needs focus distances");
}

std::optional<AssembledStack> StackAssembler::push(Frame frame) {
  if (frame.status != FrameStatus::complete) return std::nullopt;
  if (!first_sequence_) first_sequence_ = frame.sequence;
  if (frame.sequence < *first_sequence_) return std::nullopt;  // from before the stream began
  const uint64_t k = frame.sequence - *first_sequence_;
  const size_t n = schedule_.focus_D.size();
  const uint64_t stack = k / n;
  const size_t image = focus_index(schedule_, k);
  if (current_stack_ && stack < *current_stack_) return std::nullopt;  // late: already gone
  if (!current_stack_ || stack > *current_stack_) {
    bool any = false;
    for (const auto& p : pending_) any = any || p.has_value();
    if (any) ++dropped_stacks_;
    for (auto& p : pending_) p.reset();
    pending_order_.clear();
    current_stack_ = stack;
  }
  std::deque<Frame>& ring = rings_[image];
  ring.push_back(frame);
  if (ring.size() > history_) ring.pop_front();
  pending_[image] = std::move(frame);
  pending_order_.push_back(image);
  for (const auto& p : pending_)
    if (!p) return std::nullopt;
  AssembledStack out;
  out.index = stack;
  for (auto& p : pending_) {
    out.frames.push_back(std::move(*p));
    p.reset();
  }
  out.capture_order = pending_order_;
  pending_order_.clear();
  current_stack_ = stack + 1;
  return out;
}

}  // namespace mrfs::rig
