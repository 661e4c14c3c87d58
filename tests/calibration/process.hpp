#pragma once
// The demcal executable run as a child process (DEMCAL_EXE), as a user runs it.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <string>
#include <vector>

#include "support.hpp"

namespace demcal::testing {

struct Process {
  int rc = -1; ///< exit status, or 128 + signal
  std::string out, err;
};

/// Starts demcal with `args`, stdout and stderr to files; returns the child's pid.
inline pid_t spawn_demcal(const std::vector<std::string>& args, const std::string& out_file,
                          const std::string& err_file) {
  std::vector<std::string> argv_s = {DEMCAL_EXE};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o < 0 || e < 0 || ::dup2(o, 1) < 0 || ::dup2(e, 2) < 0) ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

inline int wait_status(pid_t pid) {
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Runs demcal to completion.
inline Process run_demcal(const std::vector<std::string>& args) {
  static TempDir capture;
  static std::atomic<int> n{0};
  const std::string id = std::to_string(n++);
  const std::string out = capture.file("out" + id), err = capture.file("err" + id);
  Process p;
  p.rc = wait_status(spawn_demcal(args, out, err));
  p.out = read_text(out);
  p.err = read_text(err);
  return p;
}

} // namespace demcal::testing
