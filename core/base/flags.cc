#include "core/base/flags.h"

#include <cstdlib>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"

namespace vicx {

FlagSet::FlagSet(std::string command, std::string summary)
    : command_(std::move(command)), summary_(std::move(summary)) {}

void FlagSet::String(const std::string& name, std::string* dst, std::string help) {
  order_.push_back(name);
  flags_[name] = Flag{std::move(help), *dst, false, [dst](const std::string& v) {
                        *dst = v;
                        return absl::OkStatus();
                      }};
}

void FlagSet::Int(const std::string& name, int64_t* dst, std::string help) {
  order_.push_back(name);
  flags_[name] =
      Flag{std::move(help), absl::StrCat(*dst), false, [dst](const std::string& v) {
             if (!absl::SimpleAtoi(v, dst)) {
               return absl::InvalidArgumentError(absl::StrCat("'", v, "' is not an integer"));
             }
             return absl::OkStatus();
           }};
}

void FlagSet::Int(const std::string& name, int* dst, std::string help) {
  order_.push_back(name);
  flags_[name] = Flag{std::move(help), absl::StrCat(*dst), false, [dst](const std::string& v) {
                        int parsed =
                            0;  // SimpleAtoi clamps on overflow; keep the old value on errors
                        if (!absl::SimpleAtoi(v, &parsed)) {
                          return absl::InvalidArgumentError(
                              absl::StrCat("'", v, "' is not an integer within the int range"));
                        }
                        *dst = parsed;
                        return absl::OkStatus();
                      }};
}

void FlagSet::Double(const std::string& name, double* dst, std::string help) {
  order_.push_back(name);
  flags_[name] =
      Flag{std::move(help), absl::StrCat(*dst), false, [dst](const std::string& v) {
             if (!absl::SimpleAtod(v, dst)) {
               return absl::InvalidArgumentError(absl::StrCat("'", v, "' is not a number"));
             }
             return absl::OkStatus();
           }};
}

void FlagSet::Bool(const std::string& name, bool* dst, std::string help) {
  order_.push_back(name);
  flags_[name] =
      Flag{std::move(help), *dst ? "true" : "false", true, [dst](const std::string& v) {
             if (!absl::SimpleAtob(v, dst)) {
               return absl::InvalidArgumentError(absl::StrCat("'", v, "' is not true/false"));
             }
             return absl::OkStatus();
           }};
}

absl::Status FlagSet::Set(const std::string& name, const std::string& value,
                          const std::string& origin) {
  auto it = flags_.find(name);
  if (it == flags_.end()) {
    return absl::InvalidArgumentError(
        absl::StrCat(command_, ": unknown flag --", name, " (see ", command_, " --help)"));
  }
  absl::Status st = it->second.set(value);
  if (!st.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(command_, ": ", origin, " --", name, ": ", st.message()));
  }
  return absl::OkStatus();
}

absl::Status FlagSet::Parse(int argc, char** argv, bool allow_positional) {
  for (const std::string& name : order_) {
    std::string env = absl::StrCat("VICX_", absl::StrReplaceAll(name, {{"-", "_"}}));
    absl::AsciiStrToUpper(&env);
    if (const char* v = std::getenv(env.c_str())) {
      absl::Status st = Set(name, v, absl::StrCat("environment ", env, " for"));
      if (!st.ok()) return st;
    }
  }
  for (int i = 0; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      help_ = true;
      continue;
    }
    if (arg.rfind("--", 0) != 0) {
      if (!allow_positional) {
        return absl::InvalidArgumentError(
            absl::StrCat(command_, ": unexpected argument '", arg, "' (flags are --name value)"));
      }
      positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2), value;
    const size_t eq = name.find('=');
    bool has_value = eq != std::string::npos;
    if (has_value) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    auto it = flags_.find(name);
    if (it == flags_.end() && !has_value && name.rfind("no-", 0) == 0) {
      auto neg = flags_.find(name.substr(3));
      if (neg != flags_.end() && neg->second.is_bool) {
        absl::Status st = Set(name.substr(3), "false", "flag");
        if (!st.ok()) return st;
        continue;
      }
    }
    if (it == flags_.end()) return Set(name, value, "flag");  // reports the unknown flag
    if (!has_value) {
      if (it->second.is_bool) {
        value = "true";
      } else if (i + 1 < argc) {
        value = argv[++i];
      } else {
        return absl::InvalidArgumentError(
            absl::StrCat(command_, ": flag --", name, " needs a value"));
      }
    }
    absl::Status st = Set(name, value, "flag");
    if (!st.ok()) return st;
  }
  return absl::OkStatus();
}

std::string FlagSet::Usage() const {
  std::string out = absl::StrCat("usage: ", command_, arguments_.empty() ? "" : " ", arguments_,
                                 " [--flag value ...]\n\n", summary_, "\n\nflags:\n");
  for (const std::string& name : order_) {
    const Flag& f = flags_.at(name);
    absl::StrAppend(&out, "  --", name, f.is_bool ? "" : " VALUE", "\n      ", f.help,
                    " (default: ", f.default_text.empty() ? "\"\"" : f.default_text, ")\n");
  }
  absl::StrAppend(&out,
                  "\nEvery flag can also be set as environment variable VICX_<NAME> "
                  "(upper case, dashes as underscores); flags win.\n");
  return out;
}

absl::Status UnderFlag(const absl::Status& st, const std::string& prefix) {
  if (st.ok() || absl::StartsWith(st.message(), "--")) return st;
  return absl::InvalidArgumentError(absl::StrCat(prefix, ": ", st.message()));
}

}  // namespace vicx
