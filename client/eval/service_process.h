// A local service process (vicx-server, vicx-videogen) started for the duration of a job, as
// `vicx eval` does when no running endpoint is given.
//
// The binary is started with the given flags plus --listen (127.0.0.1:0 unless given: a free
// port); its stderr goes to a
// log file, and its stdout is read until the "serving on port N" line every VICX service
// prints once it is ready (vicx-server: after its model and store are loaded). Destroying the
// handle sends SIGTERM and reaps the process (SIGKILL after a grace period); the process also
// gets SIGTERM if we die first (PR_SET_PDEATHSIG), so a killed evaluation leaves no services.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace vicx {

class ServiceProcess {
 public:
  static absl::StatusOr<std::unique_ptr<ServiceProcess>> Start(
      const std::string& binary, const std::vector<std::string>& args, const std::string& log_path,
      std::chrono::seconds ready_timeout, const std::string& listen = "127.0.0.1:0");
  ~ServiceProcess();

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }

  // OK while the process runs. Once it has exited (and from then on): Unavailable, naming the
  // program, how it ended (exit code or signal) and its log, so that a job whose calls to it
  // fail can say why instead of only "connection refused".
  absl::Status CheckRunning();

 private:
  ServiceProcess() = default;
  pid_t pid_ = -1;  // -1 once reaped
  int port_ = 0;
  int stdout_fd_ = -1;
  std::string name_, log_path_;
  absl::Status ended_;  // how it ended, once reaped
};

// A sibling program of the running one (same directory), e.g. "vicx-server" next to `vicx`.
absl::StatusOr<std::string> SiblingBinary(const std::string& name);

}  // namespace vicx
