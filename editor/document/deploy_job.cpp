#include "editor/document/deploy_job.h"

namespace mrfs::editor {

DeployJob::DeployJob(std::filesystem::path scene, std::string target)
    : target_(std::move(target)), progress_{0.0, "starting"} {
  thread_ = std::thread([this, scene = std::move(scene)] {
    auto r = pipeline::deploy(scene, target_, [this](double done, const std::string& step) {
      std::lock_guard lock(mutex_);
      progress_ = {done, step};
    });
    std::lock_guard lock(mutex_);
    result_ = std::move(r);
  });
}

DeployJob::~DeployJob() {
  if (thread_.joinable()) thread_.join();
}

DeployJob::Progress DeployJob::progress() const {
  std::lock_guard lock(mutex_);
  return progress_;
}

std::optional<core::Result<pipeline::DeployResult>> DeployJob::result() const {
  std::lock_guard lock(mutex_);
  return result_;
}

}  // namespace mrfs::editor
