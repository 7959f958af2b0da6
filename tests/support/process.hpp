// Runs the pinna executable as a child process, as users and batch jobs do:
// exit status, output, wall time and peak memory, with a deadline.
#pragma once

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace pinna::test {

struct ChildResult {
  int status = -1;          // exit status; -1 if killed or not run
  bool timedOut = false;
  std::string out, err;     // stdout and stderr
  double seconds = 0;       // wall time
  long maxRssMb = 0;        // peak resident memory of the child
};

/// Runs PINNA_EXE with `args`, `env` ("NAME=value") added to the environment,
/// killed after `timeoutSeconds`.
inline ChildResult runChild(const std::vector<std::string>& args, const std::vector<std::string>& env = {},
                            double timeoutSeconds = 120) {
  static int serial = 0;
  std::string base = std::string(PINNA_BUILD_DIR) + "/test-out/child-" + std::to_string(getpid()) + "-" +
                     std::to_string(serial++);
  std::string outPath = base + ".out", errPath = base + ".err";
  ChildResult r;
  auto start = std::chrono::steady_clock::now();
  std::fflush(stdout);  // else the child writes our buffered output again
  std::fflush(stderr);
  pid_t pid = fork();
  if (pid == 0) {
    if (!freopen(outPath.c_str(), "w", stdout) || !freopen(errPath.c_str(), "w", stderr)) _exit(127);
    for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> argv{const_cast<char*>(PINNA_EXE)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(PINNA_EXE, argv.data());
    _exit(127);
  }
  if (pid < 0) return r;
  int st = 0;
  struct rusage ru {};
  for (;;) {
    pid_t w = wait4(pid, &st, WNOHANG, &ru);
    if (w == pid) break;
    double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (t > timeoutSeconds && !r.timedOut) {
      r.timedOut = true;
      kill(pid, SIGKILL);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.maxRssMb = ru.ru_maxrss / 1024;
  auto slurp = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  r.out = slurp(outPath);
  r.err = slurp(errPath);
  std::remove(outPath.c_str());
  std::remove(errPath.c_str());
  return r;
}

/// Whether this test binary (and so pinna, built with the same flags) runs
/// under AddressSanitizer, whose shadow memory makes memory figures meaningless.
constexpr bool kSanitized =
#if defined(__SANITIZE_ADDRESS__)
    true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
    true;
#else
    false;
#endif
#else
    false;
#endif

}  // namespace pinna::test
