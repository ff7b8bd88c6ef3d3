// The runtime verbs end to end: mrfs run (files and null sinks, a real SIGTERM), bundle and
// deploy, and what they say about bad options.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "tests/pipeline/demo_fixture.h"
#include "tests/support/test_support.h"

namespace mrfs {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

std::string mrfs(const std::string& args) {
  return "MRFS_VALIDATION=1 " + test::binary_path().string() + " " + args;
}

json read_json(const fs::path& file) {
  auto text = core::read_text_file(file);
  EXPECT_TRUE(text) << file;
  return text ? json::parse(text.value()) : json();
}

TEST(RunCli, RunsTheLoopIntoAFilesSinkAndWritesCompleteStats) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  std::string out;
  ASSERT_EQ(test::run_command(mrfs("run " + scene.string() + " --frames 5 --size 48x28 "
                                   "--gaze sim:1.2 --display-lens sim --unpaced --sink files:" +
                                   (dir / "shown").string()),
                              out),
            0)
      << out;
  EXPECT_NE(out.find("ran 5 frames"), std::string::npos) << out;
  const json run = read_json(dir / "shown/run.json");
  EXPECT_EQ(run["frames"], 5);
  EXPECT_EQ(run["size"], "48x28");
  EXPECT_EQ(run["ended_by"], "frames");
  EXPECT_TRUE(run["dropped"].is_number());
  EXPECT_TRUE(run["device"].is_string());
  for (const char* stage : {"capture", "motion", "render_mix", "decompose", "sink"}) {
    EXPECT_TRUE(run["stages"][stage]["ms_p50"].is_number()) << stage;
    EXPECT_GE(double(run["stages"][stage]["ms_p95"]), double(run["stages"][stage]["ms_p50"]));
  }
  EXPECT_GT(double(run["latency_ms"]["p50"]), 0.0);
  EXPECT_EQ(run["display_lens"], "simulated lens");
  EXPECT_EQ(run["volume_clamped_eye_frames"], 0);  // 1.2 D is inside the capture's 0.5-3 D
  EXPECT_EQ(run["display_lens_commands"], 1);  // the gaze stays at 1.2 D: one move
  EXPECT_EQ(run["display_lens_errors"], 0);
  // Both eyes' panels and perceived views for every frame, indexed.
  const json frames = read_json(dir / "shown/frames.json")["frames"];
  EXPECT_EQ(frames.size(), 10u);
  EXPECT_TRUE(fs::exists(dir / "shown/left_frame_000004_panel0.png"));
  EXPECT_TRUE(fs::exists(dir / "shown/right_frame_000004_perceived_vergence.png"));
}

std::string log_text(const fs::path& log) {
  auto text = core::read_text_file(log);
  return text ? text.value() : "";
}

// Starts mrfs with its stderr going to a file; the caller signals and reaps it.
pid_t start_mrfs(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, STDERR_FILENO);
    dup2(fd, STDOUT_FILENO);
    std::vector<char*> argv;
    const std::string binary = test::binary_path().string();
    argv.push_back(const_cast<char*>(binary.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    setenv("MRFS_VALIDATION", "1", 1);
    execv(binary.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

TEST(RunCli, SigtermEndsTheRunAfterTheCurrentFrameWithCompleteFiles) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  const fs::path log = dir / "run.log";
  const pid_t pid = start_mrfs({"run", scene.string(), "--duration", "120", "--size", "48x28",
                                "--sink", "files:" + (dir / "shown").string()},
                               log);
  // The status line (every 10 frames without a terminal) says frames are flowing.
  std::string text;
  for (int i = 0; i < 600 && text.find("run: frame 10") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    text = log_text(log);
  }
  ASSERT_NE(text.find("run: frame 10"), std::string::npos) << text;
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0) << log_text(log);
  const json run = read_json(dir / "shown/run.json");
  EXPECT_EQ(run["ended_by"], "signal");
  const int frames = run["frames"];
  EXPECT_GE(frames, 10);
  // Every frame shown is complete on disk and in the index.
  const json index = read_json(dir / "shown/frames.json")["frames"];
  EXPECT_EQ(int(index.size()), 2 * frames);
  char last[64];
  std::snprintf(last, sizeof last, "right_frame_%06d_panels.exr", frames - 1);
  EXPECT_TRUE(fs::exists(dir / "shown" / last)) << last;
}

TEST(RunCli, LookingNearerThanTheCaptureCoversKeepsRunning) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);  // 0.5-3 D
  std::string out;
  ASSERT_EQ(test::run_command(mrfs("run " + scene.string() + " --frames 3 --size 48x28 "
                                   "--gaze fixed:4.5 --unpaced --sink files:" +
                                   (dir / "shown").string()),
                              out),
            0)
      << out;
  const json run = read_json(dir / "shown/run.json");
  EXPECT_EQ(run["frames"], 3);
  EXPECT_EQ(run["volume_clamped_eye_frames"], 6);  // both eyes, every frame
  EXPECT_TRUE(read_json(dir / "shown/frames.json")["frames"][0]["volume_clamped"].get<bool>());
}

TEST(RunCli, BundleDeployAndRunFromTheDeployedRelease) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  std::string out;
  ASSERT_EQ(test::run_command(mrfs("bundle " + scene.string() + " --out " +
                                   (dir / "bundle").string()),
                              out),
            0)
      << out;
  EXPECT_TRUE(fs::exists(dir / "bundle/manifest.json"));
  ASSERT_EQ(test::run_command(mrfs("deploy " + (dir / "bundle").string() + " --to " +
                                   (dir / "headset").string()),
                              out),
            0)
      << out;
  ASSERT_TRUE(fs::is_symlink(dir / "headset/current"));
  ASSERT_EQ(test::run_command(mrfs("run " + (dir / "headset/current").string() +
                                   " --frames 2 --size 48x28 --sink null --stats " +
                                   (dir / "run.json").string()),
                              out),
            0)
      << out;
  EXPECT_EQ(read_json(dir / "run.json")["frames"], 2);
  // A tampered copy is refused by name and the headset keeps what it had.
  const fs::path before = fs::read_symlink(dir / "headset/current");
  fs::copy(dir / "bundle", dir / "tampered", fs::copy_options::recursive);
  std::ofstream(dir / "tampered/scene.mrscene", std::ios::app) << " ";
  EXPECT_NE(test::run_command(mrfs("deploy " + (dir / "tampered").string() + " --to " +
                                   (dir / "headset").string()),
                              out),
            0);
  EXPECT_NE(out.find("scene.mrscene"), std::string::npos) << out;
  EXPECT_EQ(fs::read_symlink(dir / "headset/current"), before);
}

TEST(RunCli, BadOptionsAreClearErrors) {
  const fs::path dir = test::temp_dir();
  const fs::path scene = test::make_demo_over_small_capture(dir);
  struct Case {
    std::string args, says;
  };
  const std::vector<Case> cases = {
      {"run " + scene.string() + " --sink bogus", "--sink: 'bogus'"},
      {"run " + scene.string() + " --sink files", "needs --out"},
      {"run " + scene.string() + " --sink null --gaze pupil:127.0.0.1:99999", "port '99999'"},
      {"run " + scene.string() + " --sink null --gaze look:1", "--gaze: 'look:1'"},
      {"run " + scene.string() + " --sink null --display-lens magic", "--display-lens"},
      {"run " + scene.string() + " --sink null --source playback:" + (dir / "none").string(),
       (dir / "none").string()},
      {"run " + scene.string() + " --sink window:headset:0,x", "monitor 'x'"},
      {"run " + (dir / "missing.mrscene").string() + " --sink null", "missing.mrscene"},
      {"deploy " + scene.string() + " --to ssh://host", "ssh://[user@]host[:port]/dir"},
  };
  for (const Case& c : cases) {
    std::string out;
    EXPECT_NE(test::run_command(mrfs(c.args), out), 0) << c.args;
    EXPECT_NE(out.find(c.says), std::string::npos) << c.args << "\n" << out;
  }
}

}  // namespace
}  // namespace mrfs
