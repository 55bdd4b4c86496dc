// Runs a program as a child process for tests of our command-line tools: stdout and stderr to
// one log file, argv[0] the program's path. A non-zero `file_size_limit` (bytes, RLIMIT_FSIZE,
// SIGXFSZ ignored) makes every write past it fail with EFBIG: a full disk, for one process,
// without root or a small filesystem. The log file is under the same limit.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>
#include <vector>

namespace vicx::testing {

inline pid_t SpawnLogged(const std::vector<std::string>& args, const std::string& log,
                         rlim_t file_size_limit = 0) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (file_size_limit > 0) {
      ::signal(SIGXFSZ, SIG_IGN);  // ignored dispositions survive exec
      const rlimit lim{file_size_limit, file_size_limit};
      if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(125);
    }
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) ::_exit(126);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

// The exit code, or -1 if it died of a signal.
inline int RunLogged(const std::vector<std::string>& args, const std::string& log,
                     rlim_t file_size_limit = 0) {
  int status = 0;
  ::waitpid(SpawnLogged(args, log, file_size_limit), &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace vicx::testing
