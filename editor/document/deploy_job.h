// A deploy from the editor, run on its own thread so that the window keeps drawing while the
// scene is bundled, copied and verified on the headset; the UI thread reads its progress and,
// once it ended, its result.
#pragma once

#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "engine/core/result.h"
#include "runtime/pipeline/bundle.h"

namespace mrfs::editor {

class DeployJob {
 public:
  // Starts deploying the saved scene file to target (a folder or ssh://...).
  DeployJob(std::filesystem::path scene, std::string target);
  // Waits for the deploy to end: stopped halfway, a copy over ssh would leave staging files.
  ~DeployJob();
  DeployJob(const DeployJob&) = delete;
  DeployJob& operator=(const DeployJob&) = delete;

  const std::string& target() const { return target_; }
  struct Progress {
    double done = 0;   // 0 to 1
    std::string step;  // what it is doing now
  };
  Progress progress() const;
  // The result once the deploy ended; nothing while it runs.
  std::optional<core::Result<pipeline::DeployResult>> result() const;

 private:
  std::string target_;
  mutable std::mutex mutex_;
  Progress progress_;
  std::optional<core::Result<pipeline::DeployResult>> result_;
  std::thread thread_;  // last: it starts once everything it uses exists
};

}  // namespace mrfs::editor
