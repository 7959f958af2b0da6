// The `pinna` executable: exit statuses and output.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>

#include "test_util.hpp"

namespace pinna {
namespace {

struct RunResult {
  int status = -1;
  std::string out;
};

RunResult runPinna(const std::string& args) {
  std::string cmd = std::string(PINNA_EXE) + " " + args + " 2>&1";
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

const std::string kSrc = PINNA_SOURCE_DIR;

TEST(Cli, CheckDefaultEar) {
  RunResult r = runPinna("check " + kSrc + "/models/ear.ear");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find(": ok: "), std::string::npos) << r.out;
}

TEST(Cli, OverridesAreChecked) {
  EXPECT_EQ(runPinna("check " + kSrc + "/models/ear.ear -D d5=70mm -D theta1=30deg").status, 0);
  RunResult r = runPinna("check " + kSrc + "/models/ear.ear -D theta1=30");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("-D theta1:1:1: error: -D theta1 must be an angle"), std::string::npos) << r.out;
  EXPECT_EQ(runPinna("check " + kSrc + "/models/ear.ear -D d5").status, 2);
}

TEST(Cli, ErrorsPrintLocationSourceAndCaret) {
  RunResult r = runPinna("check " + kSrc + "/tests/bad/unknown_name.ear");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("tests/bad/unknown_name.ear:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("^~~~"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("hint: did you mean"), std::string::npos) << r.out;
}

TEST(Cli, UsageErrorsAndInfo) {
  EXPECT_EQ(runPinna("").status, 2);
  EXPECT_EQ(runPinna("frobnicate").status, 2);
  EXPECT_EQ(runPinna("check").status, 2);
  RunResult v = runPinna("--version");
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find("pinna 0."), std::string::npos);
  RunResult h = runPinna("--help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("check"), std::string::npos);
}

TEST(Cli, EveryBadScriptExitsWithStatusOne) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(kSrc + "/tests/bad")) {
    if (e.path().extension() != ".ear") continue;
    RunResult r = runPinna("check " + e.path().string());
    EXPECT_EQ(r.status, 1) << e.path() << "\n" << r.out;
    EXPECT_NE(r.out.find(": error: "), std::string::npos) << e.path();
    ++n;
  }
  EXPECT_GE(n, 30);
}

TEST(Cli, MissingFileIsAScriptError) {
  RunResult r = runPinna("check /nonexistent/ear.ear");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("cannot read '/nonexistent/ear.ear'"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace pinna
