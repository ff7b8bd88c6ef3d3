// Command-line helpers the verbs share: the parsed arguments (cli.h parses them), number
// parsing with clear failures, and running a GPU verb.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::app {

struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> options;
  std::set<std::string> flags;  // options that take no value, when given
  bool has(const std::string& option) const { return options.count(option) > 0; }
};


int fail(const std::string& message);
bool parse_size(const std::string& s, int& w, int& h);
bool parse_number(const std::string& s, double& out);
// An optional whole count >= 1 (left unchanged when absent).
bool parse_count(const Args& a, const char* option, int& out);
// An optional number (left unchanged when absent).
bool parse_option(const Args& a, const char* option, double& out);
// "a,b,c" -> {"a", "b", "c"} (empty parts kept, so that callers reject them).
std::vector<std::string> split_list(const std::string& s);
bool parse_list(const std::string& s, std::vector<double>& out);

core::Result<std::unique_ptr<gpu::Context>> make_context();
// Runs a verb body that needs a GPU context and prints its JSON; fails on validation errors.
int run_with_context(const std::function<core::Result<std::string>(gpu::Context&)>& body);

// The lens schedule from --schedule <file>, else from --focus, --fps, --exposure-ms,
// --lens-model and the response time (rig_commands.cpp).
core::Result<rig::LensSchedule> schedule_from_args(const Args& a);

// The rig verbs (rig_commands.cpp).
int cmd_record(const Args& a);
int cmd_calibrate_lens(const Args& a);
int cmd_signal(const Args& a);
int cmd_bench_capture(const Args& a);

// The runtime verbs (run_commands.cpp).
int cmd_run(const Args& a);
int cmd_bundle(const Args& a);
int cmd_deploy(const Args& a);
int cmd_bench_run(const Args& a);

}  // namespace mrfs::app
