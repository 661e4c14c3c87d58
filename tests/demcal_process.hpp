#pragma once
// The demcal executable (DEMCAL_EXE) run as a child process, as a user runs it; shared by the
// integration suites that need its exit status and its stdout and stderr apart.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "temp_dir.hpp"

namespace demcal::testing {

struct Process {
  int rc = -1; ///< exit status, or 128 + signal
  std::string out, err;
};

/// Starts the program argv[0] with its arguments (in directory `cwd` when given), stdout and
/// stderr to files; returns the child's pid.
inline pid_t spawn_program(std::vector<std::string> argv_s, const std::string& out_file,
                           const std::string& err_file, const std::string& cwd = "") {
  std::vector<char*> argv;
  for (auto& a : argv_s)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o < 0 || e < 0 || (!cwd.empty() && ::chdir(cwd.c_str()) != 0) || ::dup2(o, 1) < 0 ||
        ::dup2(e, 2) < 0)
      ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

/// Starts demcal with `args` (in directory `cwd` when given), stdout and stderr to files;
/// returns the child's pid.
inline pid_t spawn_demcal(const std::vector<std::string>& args, const std::string& out_file,
                          const std::string& err_file, const std::string& cwd = "") {
  std::vector<std::string> argv_s = {DEMCAL_EXE};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  return spawn_program(std::move(argv_s), out_file, err_file, cwd);
}

inline int wait_status(pid_t pid) {
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Runs demcal to completion (in `cwd` when given).
inline Process run_demcal(const std::vector<std::string>& args, const std::string& cwd = "") {
  static TempDir capture;
  static std::atomic<int> n{0};
  const std::string id = std::to_string(n++);
  const std::string out = capture.file("out" + id), err = capture.file("err" + id);
  Process p;
  p.rc = wait_status(spawn_demcal(args, out, err, cwd));
  auto slurp = [](const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  p.out = slurp(out);
  p.err = slurp(err);
  return p;
}

} // namespace demcal::testing
