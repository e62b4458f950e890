#pragma once
// The `mmst` tool as a child process for tests: started, waited for (with a deadline), killed.

#include <sys/types.h>

#include <string>
#include <vector>

namespace mmst::testing {

struct ToolRun {
  int exit_code = -1;    ///< 128 + signal when killed; -1 when it could not start or outlived the deadline
  long max_rss_kb = 0;   ///< the child's peak resident set (getrusage via wait4)
  std::string err;       ///< its stderr
  double seconds = 0;    ///< from start to exit
};

class ToolProcess {
 public:
  /// Starts `tool ARGS...` with stdout to /dev/null and stderr to a file; `env` entries
  /// ("NAME=value") are added to this process's environment.
  ToolProcess(const std::string& tool, const std::vector<std::string>& args, const std::vector<std::string>& env = {});
  ~ToolProcess();
  ToolProcess(const ToolProcess&) = delete;
  ToolProcess& operator=(const ToolProcess&) = delete;

  /// Waits up to `timeout_s` for the exit (killing the child past it: exit_code -1).
  ToolRun Wait(double timeout_s = 600);
  /// The stderr written so far.
  std::string ErrSoFar() const;
  void Kill(int signal);
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  std::string err_file_;
  double start_ = 0;
  bool reaped_ = false;
};

/// Runs `tool ARGS...` to its end.
ToolRun RunTool(const std::string& tool, const std::vector<std::string>& args);

/// A TCP port on 127.0.0.1 that was free a moment ago (bound to 0, read, released).
int FreeLoopbackPort();

}  // namespace mmst::testing
