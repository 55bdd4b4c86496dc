#include "client/eval/service_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"

namespace vicx {

absl::StatusOr<std::string> SiblingBinary(const std::string& name) {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return absl::InternalError("cannot read /proc/self/exe");
  std::string self(buf, size_t(n));
  const std::string path = JoinPath(self.substr(0, self.rfind('/')), name);
  if (::access(path.c_str(), X_OK) != 0) {
    return absl::NotFoundError(absl::StrCat(name, " is not next to ", self, " (build it, or pass ",
                                            "the address of a running one)"));
  }
  return path;
}

absl::StatusOr<std::unique_ptr<ServiceProcess>> ServiceProcess::Start(
    const std::string& binary, const std::vector<std::string>& args, const std::string& log_path,
    std::chrono::seconds ready_timeout, const std::string& listen) {
  int out[2];
  if (::pipe2(out, O_CLOEXEC) != 0) return absl::ResourceExhaustedError("pipe() failed");
  const int log = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log < 0) {
    ::close(out[0]);
    ::close(out[1]);
    return absl::UnavailableError(absl::StrCat(log_path, ": ", std::strerror(errno)));
  }
  std::vector<std::string> argv_s = {binary};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  argv_s.push_back("--listen");
  argv_s.push_back(listen);
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::unique_ptr<ServiceProcess> p(new ServiceProcess());
  p->name_ = binary.substr(binary.rfind('/') + 1);
  p->log_path_ = log_path;
  const pid_t parent = ::getpid();
  p->pid_ = ::fork();
  if (p->pid_ == 0) {
    // The service never outlives us, even when we are killed without a chance to clean up.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(1);
    ::dup2(out[1], STDOUT_FILENO);
    ::dup2(log, STDERR_FILENO);
    ::execv(binary.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(out[1]);
  ::close(log);
  if (p->pid_ < 0) {
    ::close(out[0]);
    p->pid_ = -1;
    return absl::UnavailableError(absl::StrCat("cannot start ", binary, ": fork failed"));
  }
  // Read stdout until the ready line, the process exits, or the timeout.
  const auto until = std::chrono::steady_clock::now() + ready_timeout;
  std::string text;
  const std::string marker = "serving on port ";
  while (p->port_ == 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        until - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd pfd{out[0], POLLIN, 0};
    if (::poll(&pfd, 1, int(std::min<int64_t>(left.count(), 1000))) <= 0) continue;
    char buf[512];
    const ssize_t got = ::read(out[0], buf, sizeof(buf));
    if (got <= 0) break;  // exited
    text.append(buf, size_t(got));
    const size_t at = text.find(marker);
    if (at != std::string::npos) {
      const size_t end = text.find_first_not_of("0123456789", at + marker.size());
      if (end != std::string::npos) {
        (void)absl::SimpleAtoi(text.substr(at + marker.size(), end - at - marker.size()),
                               &p->port_);
      }
    }
  }
  // Kept open while the service runs: a later line on its stdout must not kill it (SIGPIPE).
  p->stdout_fd_ = out[0];
  if (p->port_ == 0) {
    if (absl::Status ended = p->CheckRunning(); !ended.ok()) return ended;
    return absl::UnavailableError(absl::StrCat(binary, " did not become ready within ",
                                               ready_timeout.count(), " s; see ", log_path));
  }
  return p;
}

absl::Status ServiceProcess::CheckRunning() {
  if (pid_ <= 0) return ended_;
  int status = 0;
  if (::waitpid(pid_, &status, WNOHANG) != pid_) return absl::OkStatus();
  pid_ = -1;  // reaped: the destructor must not signal a pid the system may reuse
  std::string how;
  if (WIFSIGNALED(status)) {
    how = absl::StrCat("was killed by signal ", WTERMSIG(status), " (",
                       ::strsignal(WTERMSIG(status)), ")");
  } else {
    how = absl::StrCat("exited with code ", WEXITSTATUS(status));
  }
  ended_ = absl::UnavailableError(absl::StrCat(name_, " ", how, "; its log: ", log_path_));
  return ended_;
}

ServiceProcess::~ServiceProcess() {
  if (stdout_fd_ >= 0) ::close(stdout_fd_);
  if (pid_ <= 0) return;
  ::kill(pid_, SIGTERM);
  for (int i = 0; i < 100; ++i) {  // 10 s
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
}

}  // namespace vicx
