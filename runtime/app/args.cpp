#include "runtime/app/args.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace mrfs::app {

int fail(const std::string& message) {
  std::fprintf(stderr, "mrfs: %s\n", message.c_str());
  return 1;
}

bool parse_size(const std::string& s, int& w, int& h) {
  return std::sscanf(s.c_str(), "%dx%d", &w, &h) == 2 && w > 0 && h > 0 && w <= 16384 && h <= 16384;
}

bool parse_number(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end && *end == '\0' && !s.empty() && std::isfinite(out);
}

bool parse_count(const Args& a, const char* option, int& out) {
  if (!a.options.count(option)) return true;
  double v;
  if (!parse_number(a.options.at(option), v) || v < 1 || v != std::floor(v) || v > 1e9)
    return false;
  out = int(v);
  return true;
}

bool parse_option(const Args& a, const char* option, double& out) {
  return !a.options.count(option) || parse_number(a.options.at(option), out);
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> parts;
  for (size_t start = 0; start <= s.size();) {
    const size_t comma = std::min(s.find(',', start), s.size());
    parts.push_back(s.substr(start, comma - start));
    start = comma + 1;
  }
  return parts;
}

bool parse_list(const std::string& s, std::vector<double>& out) {
  for (const std::string& part : split_list(s)) {
    double v;
    if (!parse_number(part, v)) return false;
    out.push_back(v);
  }
  return !out.empty();
}

core::Result<std::unique_ptr<gpu::Context>> make_context() {
  return gpu::Context::create(gpu::ContextOptions::from_environment());
}

int run_with_context(const std::function<core::Result<std::string>(gpu::Context&)>& body) {
  auto ctx = make_context();
  if (!ctx) return fail(ctx.error().message);
  auto text = body(*ctx.value());
  if (!text) return fail(text.error().message);
  std::fputs(text.value().c_str(), stdout);
  if (ctx.value()->validation_error_count() > 0) return fail("Vulkan validation reported errors");
  return 0;
}

}  // namespace mrfs::app
