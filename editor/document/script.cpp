#include "editor/document/script.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "engine/core/file_io.h"
#include "runtime/pipeline/bundle.h"

namespace mrfs::editor {
namespace fs = std::filesystem;
using core::make_error;

std::vector<std::string> split_command(const std::string& line) {
  std::vector<std::string> words;
  size_t i = 0;
  auto skip_spaces = [&] {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
  };
  skip_spaces();
  while (i < line.size()) {
    // set COMPONENT.FIELD <the rest is JSON>
    if (words.size() == 2 && words[0] == "set") {
      size_t end = line.find_last_not_of(" \t\r");
      words.push_back(line.substr(i, end + 1 - i));
      break;
    }
    std::string word;
    if (line[i] == '"') {
      ++i;
      while (i < line.size() && line[i] != '"') word += line[i++];
      ++i;  // the closing quote
    } else {
      while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r')
        word += line[i++];
    }
    words.push_back(word);
    skip_spaces();
    if (i < line.size() && line[i] == '\r') break;
  }
  return words;
}

core::Status ScriptRunner::need_view(const std::string& command) const {
  if (view_) return core::ok_status();
  return make_error("'" + command + "' needs the editor's viewport (run with a window)");
}

core::Status ScriptRunner::run_line(const std::string& line) {
  const auto words = split_command(line);
  if (words.empty() || words[0].rfind("#", 0) == 0) return core::ok_status();
  if (auto s = run(words); !s) return make_error(words[0] + ": " + s.error().message);
  return core::ok_status();
}

std::vector<std::string> script_lines(const std::string& text) {
  std::vector<std::string> lines;
  for (size_t start = 0; start < text.size();) {
    const size_t end = std::min(text.find('\n', start), text.size());
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return lines;
}

core::Status ScriptRunner::run_file(const fs::path& script) {
  auto text = core::read_text_file(script);
  if (!text) return text.error();
  const std::vector<std::string> lines = script_lines(text.value());
  for (size_t i = 0; i < lines.size() && !quit_; ++i)
    if (auto s = run_line(lines[i]); !s)
      return make_error(script.string() + ":" + std::to_string(i + 1) + ": " + s.error().message);
  return core::ok_status();
}

core::Status ScriptRunner::run(const std::vector<std::string>& w) {
  const std::string& c = w[0];
  const size_t n = w.size() - 1;  // arguments
  auto args = [&](size_t least, size_t most, const char* usage) -> core::Status {
    if (n < least || n > most) return make_error("usage: " + std::string(usage));
    return core::ok_status();
  };
  auto said = [&](const std::string& what) {
    if (log_) log_(what);
  };
  auto selected = [&]() -> core::Result<core::Entity> {
    if (doc_.selected().is_null()) return make_error("nothing is selected (select NAME first)");
    return doc_.selected();
  };
  auto number = [](const std::string& s, double& out) {
    char* end = nullptr;
    out = std::strtod(s.c_str(), &end);
    return !s.empty() && *end == '\0';
  };

  if (c == "new") {
    if (auto s = args(0, 1, "new [FOLDER]"); !s) return s;
    const fs::path folder = n ? fs::path(w[1]) : fs::current_path();
    std::error_code ec;
    fs::create_directories(folder, ec);  // where the new scene will be saved
    if (ec) return make_error(folder.string() + ": " + ec.message());
    doc_.new_scene(folder);
    return core::ok_status();
  }
  if (c == "open") {
    if (auto s = args(1, 1, "open PATH"); !s) return s;
    return doc_.open(w[1]);
  }
  if (c == "recover") {
    if (auto s = args(1, 1, "recover PATH"); !s) return s;
    return doc_.recover(w[1]);
  }
  if (c == "save") {
    if (auto s = args(0, 1, "save [PATH]"); !s) return s;
    auto s = n ? doc_.save(fs::path(w[1])) : doc_.save();
    if (s) said("saved " + doc_.path().string());
    return s;
  }
  if (c == "import") {
    if (auto s = args(1, 1, "import PATH"); !s) return s;
    auto e = doc_.import_model(w[1]);
    if (!e) return e.error();
    said("imported " + w[1] + " as " + doc_.name_of(e.value()));
    return core::ok_status();
  }
  if (c == "add-entity") {
    if (auto s = args(1, 2, "add-entity NAME [TEMPLATE]"); !s) return s;
    auto t = n == 2 ? parse_entity_template(w[2]) : core::Result<EntityTemplate>(EntityTemplate::empty);
    if (!t) return t.error();
    if (auto e = doc_.add_entity(w[1], t.value()); !e) return e.error();
    return core::ok_status();
  }
  if (c == "select") {
    if (auto s = args(1, 1, "select NAME"); !s) return s;
    return doc_.select_by_name(w[1]);
  }
  if (c == "add-component" || c == "remove-component" || c == "reset-component") {
    if (auto s = args(1, 1, (c + " COMPONENT").c_str()); !s) return s;
    auto e = selected();
    if (!e) return e.error();
    if (c == "add-component") return doc_.add_component(e.value(), w[1]);
    if (c == "remove-component") return doc_.remove_component(e.value(), w[1]);
    return doc_.reset_component(e.value(), w[1]);
  }
  if (c == "set") {
    if (auto s = args(2, 2, "set COMPONENT.FIELD JSON_VALUE"); !s) return s;
    auto e = selected();
    if (!e) return e.error();
    return doc_.set_field_json(e.value(), w[1], w[2]);
  }
  if (c == "rename") {
    if (auto s = args(1, 1, "rename NAME"); !s) return s;
    auto e = selected();
    if (!e) return e.error();
    return doc_.rename(e.value(), w[1]);
  }
  if (c == "parent") {
    if (auto s = args(1, 1, "parent NAME|-"); !s) return s;
    auto e = selected();
    if (!e) return e.error();
    const core::Entity parent = w[1] == "-" ? core::null_entity : doc_.find(w[1]);
    if (w[1] != "-" && parent.is_null()) return make_error("no entity named '" + w[1] + "'");
    return doc_.reparent(e.value(), parent);
  }
  if (c == "delete") {
    if (auto s = args(0, 0, "delete"); !s) return s;
    return doc_.delete_selected();
  }
  if (c == "duplicate") {
    if (auto s = args(0, 0, "duplicate"); !s) return s;
    if (auto e = doc_.duplicate_selected(); !e) return e.error();
    return core::ok_status();
  }
  if (c == "undo" || c == "redo") {
    if (auto s = args(0, 0, c.c_str()); !s) return s;
    return c == "undo" ? doc_.undo() : doc_.redo();
  }
  if (c == "bundle" || c == "deploy") {
    if (auto s = args(1, 1, c == "bundle" ? "bundle DIR" : "deploy TARGET"); !s) return s;
    if (doc_.path().empty() || doc_.dirty())
      return make_error("the scene has unsaved changes: save it first");
    if (c == "bundle") {
      auto m = pipeline::make_bundle(doc_.path(), w[1]);
      if (!m) return m.error();
      said("bundled " + std::to_string(m.value().files.size()) + " files into " + w[1]);
      return core::ok_status();
    }
    // One line per step (bundling, checking, copying, ...), not per file copied.
    std::string last_step;
    auto d = pipeline::deploy(doc_.path(), w[1], [&](double done, const std::string& step) {
      const std::string kind = step.substr(0, step.find(' '));
      if (kind == last_step) return;
      last_step = kind;
      said("deploy " + std::to_string(int(std::lround(100 * done))) + "%: " + step);
    });
    if (!d) return d.error();
    said("deployed to " + w[1] + ": " + d.value().release + " is current, verified");
    return core::ok_status();
  }
  if (c == "quit") {
    if (auto s = args(0, 0, "quit"); !s) return s;
    quit_ = true;
    return core::ok_status();
  }
  if (c == "capture-seek" || c == "capture-play") {
    if (auto s = args(1, 1, (c + (c == "capture-seek" ? " FRAME" : " FRAMES")).c_str()); !s)
      return s;
    double v;
    if (!number(w[1], v) || v < 0 || v != int(v)) return make_error("'" + w[1] + "' is not a count");
    if (auto s = need_view(c); !s) return s;
    return c == "capture-seek" ? view_->capture_seek(int(v)) : view_->capture_play(int(v));
  }
  if (c == "focus") {
    if (auto s = args(1, 1, "focus D"); !s) return s;
    double d;
    if (!number(w[1], d) || d < 0) return make_error("'" + w[1] + "' is not diopters");
    if (auto s = need_view(c); !s) return s;
    return view_->focus(d);
  }
  if (c == "view") {
    if (auto s = args(1, 1, "view left|right|headset|depth|free"); !s) return s;
    if (w[1] != "left" && w[1] != "right" && w[1] != "free" && w[1] != "headset" && w[1] != "depth")
      return make_error("'" + w[1] + "' is not left, right, headset, depth or free");
    if (auto s = need_view(c); !s) return s;
    return view_->view(w[1]);
  }
  if (c == "screenshot") {
    if (auto s = args(1, 1, "screenshot PATH"); !s) return s;
    if (auto s = need_view(c); !s) return s;
    return view_->screenshot(w[1]);
  }
  return make_error("unknown command (see the README's editor commands)");
}

}  // namespace mrfs::editor
