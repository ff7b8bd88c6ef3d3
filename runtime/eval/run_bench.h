// `mrfs bench run`: the runtime loop (runtime/pipeline/run_loop.h) at each size, pipelined
// and serial (capture on the loop's thread), on whatever device it finds: fps, per-stage ms,
// latency, and the pipelined throughput against the sum of its stages and the serial run.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "runtime/pipeline/run_loop.h"

namespace mrfs::eval {

core::Result<std::string> bench_run(gpu::Context& ctx, const pipeline::RunOptions& base,
                                    const std::vector<std::pair<int, int>>& sizes);

}  // namespace mrfs::eval
