// A one-line progress bar with rate and ETA for long jobs (collection, evaluation).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace vicx {

class Progress {
 public:
  // `total` units of work (e.g. episodes); `done` already finished before this run (resume).
  Progress(std::string label, int64_t total, int64_t done);
  // Records finished units and `items` secondary items (e.g. frames) and redraws at most 5x/s.
  void Advance(int64_t units, int64_t items);
  // For units of very different sizes (a collection's episodes): the items the remaining units
  // are expected to take; from then on the ETA is that at this run's item rate, not the
  // remaining units at its unit rate.
  void SetRemainingItems(int64_t items) { remaining_items_ = items; }
  void Finish();

 private:
  void Draw(bool force);
  std::string label_;
  int64_t total_, done_, done_at_start_, items_ = 0, remaining_items_ = -1;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool tty_;
};

}  // namespace vicx
