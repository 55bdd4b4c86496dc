// Runs independent jobs in forked worker processes and hands each result to the parent.
//
// Why processes and not threads: a worker owns MuJoCo scenes, an OSMesa context and gRPC
// channels, none of which may be shared across threads, and a crash in one job must not take
// the others' finished work with it. Worker w of n runs jobs w, w + n, ...; each finished job's
// result (one line of text) comes back over a pipe, and only the parent writes files, so
// results are committed in one place. A job error stops every worker and is returned.
//
// Workers inherit only stdin/stdout/stderr and their pipe (every other descriptor is closed, so
// a killed parent's locks die with it). The caller must not have started threads that libraries
// rely on after fork (OSMesa's rasteriser threads, gRPC's): create renderers and channels inside
// the workers (`make_runner` runs in each child).
#pragma once

#include <functional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace vicx {

// Runs one job in a worker; the returned text must not contain newlines.
using JobRunner = std::function<absl::StatusOr<std::string>(size_t job)>;
// Called once in each worker process before its first job.
using RunnerFactory = std::function<absl::StatusOr<JobRunner>()>;
// Called in the parent for each finished job, in completion order; an error stops the run.
using ResultSink = std::function<absl::Status(size_t job, const std::string& result)>;

// `what` names the run in errors ("collect", "eval"). workers >= 1.
absl::Status RunForked(const std::string& what, int workers, size_t num_jobs,
                       const RunnerFactory& make_runner, const ResultSink& on_result);

}  // namespace vicx
