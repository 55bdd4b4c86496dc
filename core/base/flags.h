// Command-line flags for `vicx <verb> --flag value` tools and servers.
//
// Each verb declares its own flag set, so `vicx collect --help` lists only what collect
// takes, an unknown or malformed flag is an error naming the flag, and every flag can also be
// set from the environment (VICX_<FLAG_NAME> with dashes as underscores) for services.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"

namespace vicx {

class FlagSet {
 public:
  FlagSet(std::string command, std::string summary);

  void String(const std::string& name, std::string* dst, std::string help);
  void Int(const std::string& name, int64_t* dst, std::string help);
  // An int field bound directly; a value outside int's range is an error naming the flag.
  void Int(const std::string& name, int* dst, std::string help);
  void Double(const std::string& name, double* dst, std::string help);
  void Bool(const std::string& name, bool* dst, std::string help);

  // Parses argv (after the verb). `--help` sets help_requested(). Environment values are
  // applied first so explicit flags win. Positional arguments are collected in positional().
  absl::Status Parse(int argc, char** argv, bool allow_positional = false);

  bool help_requested() const { return help_; }
  const std::vector<std::string>& positional() const { return positional_; }
  // The usage line's arguments before the flags (positional ones, required flags), e.g.
  // "VIDEO.mp4|FRAME_DIR": "usage: COMMAND VIDEO.mp4|FRAME_DIR [--flag value ...]".
  void SetArguments(std::string arguments) { arguments_ = std::move(arguments); }
  std::string Usage() const;

 private:
  struct Flag {
    std::string help;
    std::string default_text;
    bool is_bool = false;
    std::function<absl::Status(const std::string&)> set;
  };
  absl::Status Set(const std::string& name, const std::string& value, const std::string& origin);

  std::string command_, summary_;
  std::map<std::string, Flag> flags_;
  std::vector<std::string> order_;
  std::vector<std::string> positional_;
  std::string arguments_;
  bool help_ = false;
};

// `st` as an invalid-argument error under `prefix` ("--tasks: task 'reach'"), unless its message
// already names a flag (starts with "--"): then it is returned as it is.
absl::Status UnderFlag(const absl::Status& st, const std::string& prefix);

}  // namespace vicx
