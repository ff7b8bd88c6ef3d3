#include "runtime/eval/run_bench.h"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "engine/core/log.h"

namespace mrfs::eval {
using json = nlohmann::ordered_json;

core::Result<std::string> bench_run(gpu::Context& ctx, const pipeline::RunOptions& base,
                                    const std::vector<std::pair<int, int>>& sizes) {
  json runs = json::array();
  for (auto [w, h] : sizes) {
    const std::string size = std::to_string(w) + "x" + std::to_string(h);
    json entry = {{"size", size}};
    for (bool pipelined : {true, false}) {
      pipeline::RunOptions o = base;
      o.width_px = w;
      o.height_px = h;
      o.pipelined = pipelined;
      core::log_info("bench run: " + size + (pipelined ? ", pipelined" : ", serial") + ", " +
                     std::to_string(o.frames) + " frames");
      auto r = pipeline::run(ctx, o);
      if (!r) return r.error();
      const json stats = json::parse(r.value().stats_json);
      entry[pipelined ? "pipelined" : "serial"] = {
          {"fps", stats["fps"]},
          {"eyes", stats["eyes"]},
          {"serial_ms_per_frame", stats["serial_ms_per_frame"]},
          {"dropped", stats["dropped"]},
          {"latency_ms", stats["latency_ms"]},
          {"stages", stats["stages"]},
          {"motion", stats["motion"]}};
    }
    // One frame is both eyes; the sum of stages is what a loop without overlap takes: the
    // serial run's stage times (its capture is the time to make a stack, where the pipelined
    // run's is only the wait for one).
    const double serial_ms = entry["serial"]["serial_ms_per_frame"].get<double>();
    const double fps = entry["pipelined"]["fps"].get<double>();
    entry["sum_of_stages_fps"] = serial_ms > 0 ? 1000.0 / serial_ms : 0.0;
    entry["speedup_over_sum_of_stages"] = fps * serial_ms / 1000.0;
    entry["speedup_over_serial_run"] =
        fps / std::max(1e-9, entry["serial"]["fps"].get<double>());
    runs.push_back(entry);
  }
  json doc = {{"device", ctx.device_name()},
              {"scene", base.scene.string()},
              {"source", base.source},
              {"frames", base.frames},
              {"runs", runs}};
  return doc.dump(2) + "\n";
}

}  // namespace mrfs::eval
