#include "core/base/flags.h"

#include <gtest/gtest.h>

#include <cstdlib>

namespace vicx {
namespace {

struct Args {
  explicit Args(std::vector<std::string> a) : s(std::move(a)) {
    for (auto& x : s) p.push_back(x.data());
  }
  int argc() { return int(p.size()); }
  char** argv() { return p.data(); }
  std::vector<std::string> s;
  std::vector<char*> p;
};

TEST(Flags, ParsesAllForms) {
  std::string out = "x";
  int64_t n = 1;
  double d = 0;
  bool b = false, c = true;
  FlagSet f("t", "test");
  f.String("out", &out, "");
  f.Int("count", &n, "");
  f.Double("rate", &d, "");
  f.Bool("rgb", &b, "");
  f.Bool("color", &c, "");
  Args a({"--out", "dir", "--count=42", "--rate", "0.5", "--rgb", "--no-color"});
  ASSERT_TRUE(f.Parse(a.argc(), a.argv()).ok());
  EXPECT_EQ(out, "dir");
  EXPECT_EQ(n, 42);
  EXPECT_DOUBLE_EQ(d, 0.5);
  EXPECT_TRUE(b);
  EXPECT_FALSE(c);
}

TEST(Flags, ErrorsNameTheFlag) {
  int64_t n = 1;
  FlagSet f("vicx collect", "");
  f.Int("workers", &n, "");
  Args bad({"--workers", "two"});
  absl::Status st = f.Parse(bad.argc(), bad.argv());
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("--workers"), absl::string_view::npos);
  FlagSet g("vicx collect", "");
  g.Int("workers", &n, "");
  Args unknown({"--wrokers", "2"});
  st = g.Parse(unknown.argc(), unknown.argv());
  EXPECT_NE(st.message().find("unknown flag --wrokers"), absl::string_view::npos);
  FlagSet h("vicx collect", "");
  h.Int("workers", &n, "");
  Args missing({"--workers"});
  EXPECT_FALSE(h.Parse(missing.argc(), missing.argv()).ok());
  FlagSet k("vicx collect", "");
  Args positional({"stray"});
  EXPECT_FALSE(k.Parse(positional.argc(), positional.argv()).ok());
}

TEST(Flags, IntFieldsAreBoundDirectlyAndRangeChecked) {
  int n = 5;
  FlagSet f("vicx t", "test");
  f.Int("n", &n, "an int field");
  std::vector<std::string> args = {"--n", "-42"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  ASSERT_TRUE(f.Parse(int(argv.size()), argv.data()).ok());
  EXPECT_EQ(n, -42);
  std::vector<std::string> big = {"--n", "4294967301"};  // 2^32 + 5 must not wrap to 5
  std::vector<char*> bargv;
  for (auto& a : big) bargv.push_back(a.data());
  FlagSet g("vicx t", "test");
  g.Int("n", &n, "an int field");
  const absl::Status st = g.Parse(int(bargv.size()), bargv.data());
  EXPECT_FALSE(st.ok());
  EXPECT_NE(std::string(st.message()).find("--n"), std::string::npos) << st;
  EXPECT_EQ(n, -42);
}

TEST(Flags, EnvironmentIsOverriddenByFlags) {
  std::string out, mode;
  FlagSet f("t", "");
  f.String("out-dir", &out, "");
  f.String("mode", &mode, "");
  setenv("VICX_OUT_DIR", "from-env", 1);
  setenv("VICX_MODE", "env-mode", 1);
  Args a({"--mode", "flag-mode"});
  ASSERT_TRUE(f.Parse(a.argc(), a.argv()).ok());
  EXPECT_EQ(out, "from-env");
  EXPECT_EQ(mode, "flag-mode");
  unsetenv("VICX_OUT_DIR");
  unsetenv("VICX_MODE");
}

TEST(Flags, HelpListsFlagsWithDefaults) {
  int64_t n = 7;
  FlagSet f("vicx demo", "summary");
  f.Int("seed", &n, "episode seed");
  Args a({"--help"});
  ASSERT_TRUE(f.Parse(a.argc(), a.argv()).ok());
  EXPECT_TRUE(f.help_requested());
  EXPECT_NE(f.Usage().find("--seed VALUE"), std::string::npos);
  EXPECT_NE(f.Usage().find("(default: 7)"), std::string::npos);
}

TEST(UnderFlag, PrefixesAnErrorUnlessItNamesItsOwnFlag) {
  EXPECT_EQ(UnderFlag(absl::NotFoundError("no file 'x'"), "--task").message(),
            "--task: no file 'x'");
  EXPECT_EQ(UnderFlag(absl::NotFoundError("no file 'x'"), "--task").code(),
            absl::StatusCode::kInvalidArgument);
  const absl::Status own = absl::NotFoundError("--scene-dir: no file 'x'");
  EXPECT_EQ(UnderFlag(own, "--task"), own);
  EXPECT_TRUE(UnderFlag(absl::OkStatus(), "--task").ok());
}

}  // namespace
}  // namespace vicx
