#include "core/base/forked_workers.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "core/base/file_util.h"

namespace vicx {
namespace {

struct Child {
  pid_t pid;
  int fd;
  std::string buf;
};

void WriteLine(int fd, const std::string& line) { (void)WriteAll(fd, line, "worker pipe"); }

std::string OneLine(absl::string_view s) { return absl::StrReplaceAll(s, {{"\n", " "}}); }

[[noreturn]] void ChildMain(int fd, int w, int n, size_t num_jobs, const RunnerFactory& make) {
  // Drop every descriptor inherited from the parent but the pipe: a worker must not keep the
  // parent's directory lock (flock) alive after the parent is killed, or a resumed run finds
  // the directory still locked while the orphaned workers wind down.
  if (fd > 3) ::close_range(3, unsigned(fd) - 1, 0);
  ::close_range(unsigned(fd) + 1, ~0U, 0);
  auto runner = make();
  if (!runner.ok()) {
    WriteLine(fd, absl::StrCat("E ", w, " ", OneLine(runner.status().ToString()), "\n"));
    ::_exit(1);
  }
  for (size_t j = size_t(w); j < num_jobs; j += size_t(n)) {
    auto r = (*runner)(j);
    if (!r.ok()) {
      WriteLine(fd, absl::StrCat("E ", j, " ", OneLine(r.status().ToString()), "\n"));
      ::_exit(1);
    }
    WriteLine(fd, absl::StrCat("D ", j, " ", OneLine(*r), "\n"));
  }
  ::_exit(0);
}

}  // namespace

absl::Status RunForked(const std::string& what, int workers, size_t num_jobs,
                       const RunnerFactory& make_runner, const ResultSink& on_result) {
  if (workers < 1) return absl::InvalidArgumentError(absl::StrCat(what, ": workers must be >= 1"));
  std::vector<Child> children;
  absl::Status error;
  const int n = int(std::min<size_t>(size_t(workers), num_jobs));
  const pid_t parent = ::getpid();
  for (int w = 0; w < n; ++w) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) {
      error = absl::ResourceExhaustedError(absl::StrCat(what, ": pipe() failed"));
      break;
    }
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::close(fds[0]);
      ::close(fds[1]);
      error = absl::ResourceExhaustedError(absl::StrCat(what, ": fork() failed"));
      break;
    }
    if (pid == 0) {
      ::close(fds[0]);
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);  // never outlive the parent
      if (::getppid() != parent) ::_exit(1);
      ChildMain(fds[1], w, n, num_jobs, make_runner);
    }
    ::close(fds[1]);
    children.push_back({pid, fds[0], ""});
  }
  auto stop_all = [&] {
    for (Child& c : children) ::kill(c.pid, SIGTERM);
  };
  // On any error every started worker is stopped, and every worker is always reaped.
  if (!error.ok()) stop_all();
  size_t open = children.size();
  while (open > 0) {
    std::vector<pollfd> pfds;
    std::vector<Child*> who;
    for (Child& c : children) {
      if (c.fd >= 0) {
        pfds.push_back({c.fd, POLLIN, 0});
        who.push_back(&c);
      }
    }
    if (::poll(pfds.data(), pfds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      if (error.ok()) error = absl::InternalError(absl::StrCat(what, ": poll() failed"));
      stop_all();
      for (Child& c : children) {
        if (c.fd >= 0) ::close(c.fd);
        c.fd = -1;
      }
      break;
    }
    for (size_t i = 0; i < pfds.size(); ++i) {
      if (!(pfds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      Child& c = *who[i];
      char buf[65536];
      const ssize_t got = ::read(c.fd, buf, sizeof(buf));
      if (got <= 0) {
        ::close(c.fd);
        c.fd = -1;
        --open;
        continue;
      }
      c.buf.append(buf, size_t(got));
      size_t nl;
      while ((nl = c.buf.find('\n')) != std::string::npos) {
        const std::string line = c.buf.substr(0, nl);
        c.buf.erase(0, nl + 1);
        const size_t sp = line.find(' ', 2);
        size_t job = 0;
        if (line.size() < 3 || sp == std::string::npos ||
            !absl::SimpleAtoi(line.substr(2, sp - 2), &job)) {
          continue;
        }
        if (line[0] == 'D' && error.ok()) {
          absl::Status st = on_result(job, line.substr(sp + 1));
          if (!st.ok()) {
            error = st;
            stop_all();
          }
        } else if (line[0] == 'E' && error.ok()) {
          error = absl::InternalError(
              absl::StrCat(what, " worker failed on job ", job, ": ", line.substr(sp + 1)));
          stop_all();
        }
      }
    }
  }
  for (Child& c : children) {
    int status = 0;
    ::waitpid(c.pid, &status, 0);
    if (error.ok() && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
      error = absl::InternalError(absl::StrCat(what, " worker ", c.pid, " exited abnormally"));
    }
  }
  return error;
}

}  // namespace vicx
