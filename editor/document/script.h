// Editor scripts: one command a line, the same commands the UI issues (README, "Editor").
// Blank lines and lines starting with # are skipped; the first failing line stops the script
// with "<file>:<line>: <command>: <why>".
//
//   new [FOLDER]               open PATH                  save [PATH]
//   import PATH                add-entity NAME [TEMPLATE]  select NAME
//   add-component COMPONENT    remove-component COMPONENT  reset-component COMPONENT
//   set COMPONENT.FIELD JSON   rename NAME                 parent NAME|-
//   delete  duplicate  undo  redo  recover PATH
//   bundle DIR                 deploy TARGET              quit
//   capture-seek FRAME  capture-play FRAMES  focus D  view left|right|headset|depth|free
//   screenshot PATH            (these need the viewport: a ViewCommands)
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "editor/document/document.h"
#include "engine/core/result.h"

namespace mrfs::editor {

// What the viewport does for scripts; the UI implements it.
class ViewCommands {
 public:
  virtual ~ViewCommands() = default;
  virtual core::Status capture_seek(int frame) = 0;
  virtual core::Status capture_play(int frames) = 0;
  virtual core::Status focus(double diopters) = 0;
  virtual core::Status view(const std::string& which) = 0;
  virtual core::Status screenshot(const std::filesystem::path& png) = 0;
};

// The words of a command line: split at spaces, except inside "double quotes" (for names and
// paths with spaces) and after `set`'s field, whose JSON value is the rest of the line.
std::vector<std::string> split_command(const std::string& line);

// A script's text as its lines (line k of the file at index k - 1).
std::vector<std::string> script_lines(const std::string& text);

class ScriptRunner {
 public:
  // `view` may be null (no viewport): its commands then fail, saying so.
  ScriptRunner(Document& document, ViewCommands* view) : doc_(document), view_(view) {}

  // Runs one command line. `quit` sets quit_requested().
  core::Status run_line(const std::string& line);
  // Runs a file of command lines; stops at the first failure, naming its line.
  core::Status run_file(const std::filesystem::path& script);
  bool quit_requested() const { return quit_; }
  // Where the log of what each command did goes (the editor's log pane; stdout headless).
  void set_log(std::function<void(const std::string&)> log) { log_ = std::move(log); }

 private:
  core::Status run(const std::vector<std::string>& words);
  core::Status need_view(const std::string& command) const;

  Document& doc_;
  ViewCommands* view_;
  bool quit_ = false;
  std::function<void(const std::string&)> log_;
};

}  // namespace mrfs::editor
