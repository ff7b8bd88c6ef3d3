// The verbs' command lines, declared once: each verb's positional arguments, options (with the
// value they take, or none for a flag) and what it does. CLI11 parses them, so that an option
// a verb does not know, a missing value or a misspelling is an error that names it (with the
// closest valid option), and `mrfs <verb> --help` lists the verb's options. `mrfs --help` is
// made from the same declarations.
//
// Exit codes: 0 done, 1 failed, 2 usage (unknown verb or option, missing value).
#pragma once

#include <string>
#include <variant>
#include <vector>

#include "runtime/app/args.h"

namespace mrfs::app {

struct OptionSpec {
  std::string name;   // --name
  std::string value;  // what it takes, e.g. "WxH"; empty: a flag
  std::string help;
};

struct VerbSpec {
  std::string verb;         // "play", "bench render"
  std::string positionals;  // e.g. "<scene.mrscene>"; empty: none
  std::string description;  // what the verb does (a paragraph)
  std::vector<OptionSpec> options;
};

const std::vector<VerbSpec>& verb_specs();
// The verb named by argv[1] (and argv[2] for two-word verbs), or nullptr.
const VerbSpec* find_verb(int argc, char** argv);
// Every verb with its options and description: `mrfs --help`.
std::string usage_text();

// Parses the verb's arguments (after its words) into Args. On --help it prints the verb's help
// and returns 0; on a usage error it prints the error, naming the option, and returns 2.
std::variant<Args, int> parse_verb_args(const VerbSpec& spec, int argc, char** argv);

// The known option nearest to `unknown` by edit distance, if it is near enough to be a slip.
std::string closest_option(const std::string& unknown, const std::vector<OptionSpec>& known);

}  // namespace mrfs::app
