#include "core/base/progress.h"

#include <unistd.h>

#include <cstdio>

#include "absl/strings/str_format.h"

namespace vicx {

Progress::Progress(std::string label, int64_t total, int64_t done)
    : label_(std::move(label)),
      total_(total),
      done_(done),
      done_at_start_(done),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_),
      tty_(isatty(STDERR_FILENO)) {
  Draw(true);
}

void Progress::Advance(int64_t units, int64_t items) {
  done_ += units;
  items_ += items;
  Draw(false);
}

void Progress::Finish() {
  Draw(true);
  if (tty_) std::fputc('\n', stderr);
}

void Progress::Draw(bool force) {
  const auto now = std::chrono::steady_clock::now();
  const double since_draw = std::chrono::duration<double>(now - last_draw_).count();
  // Off a terminal (CI logs) print a line every 10 s instead of redrawing in place.
  if (!force && since_draw < (tty_ ? 0.2 : 10.0)) return;
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const int64_t this_run = done_ - done_at_start_;
  const double rate = elapsed > 0 ? this_run / elapsed : 0;
  const double item_rate = elapsed > 0 ? items_ / elapsed : 0;
  double eta = rate > 0 ? (total_ - done_) / rate : 0;
  if (remaining_items_ >= 0) eta = item_rate > 0 ? remaining_items_ / item_rate : 0;
  constexpr int kWidth = 30;
  const int filled = total_ > 0 ? int(kWidth * done_ / total_) : kWidth;
  std::string bar(filled, '#');
  bar.append(kWidth - filled, '.');
  const std::string line = absl::StrFormat(
      "%s [%s] %d/%d  %d frames  %.1f frames/s  ETA %d:%02d:%02d", label_, bar, done_, total_,
      items_, item_rate, int(eta) / 3600, (int(eta) / 60) % 60, int(eta) % 60);
  std::fprintf(stderr, tty_ ? "\r%s\033[K" : "%s\n", line.c_str());
  std::fflush(stderr);
}

}  // namespace vicx
