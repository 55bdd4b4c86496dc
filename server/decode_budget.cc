#include "server/decode_budget.h"

#include <malloc.h>

#include "absl/strings/str_cat.h"

namespace vicx::server {

DecodeBudget::Reservation& DecodeBudget::Reservation::operator=(Reservation&& o) noexcept {
  if (this != &o) {
    if (budget_ != nullptr) budget_->Give(bytes_);
    budget_ = o.budget_;
    bytes_ = o.bytes_;
    o.budget_ = nullptr;
    o.bytes_ = 0;
  }
  return *this;
}

DecodeBudget::Reservation::~Reservation() {
  if (budget_ != nullptr) budget_->Give(bytes_);
}

absl::Status DecodeBudget::Reservation::Grow(int64_t bytes) {
  if (budget_ == nullptr) return absl::FailedPreconditionError("an empty reservation cannot grow");
  if (absl::Status st = budget_->Take(bytes); !st.ok()) return st;
  bytes_ += bytes;
  return absl::OkStatus();
}

absl::StatusOr<DecodeBudget::Reservation> DecodeBudget::Reserve(int64_t bytes) {
  if (absl::Status st = Take(bytes); !st.ok()) return st;
  Reservation r;
  r.budget_ = this;
  r.bytes_ = bytes;
  return r;
}

int64_t DecodeBudget::in_use() const {
  std::lock_guard<std::mutex> lock(mu_);
  return in_use_;
}

absl::Status DecodeBudget::Take(int64_t bytes) {
  if (bytes < 0) return absl::InvalidArgumentError("a reservation of negative bytes");
  std::lock_guard<std::mutex> lock(mu_);
  if (bytes > limit_ - in_use_) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "decoded frames: this request needs ", (bytes + (1 << 20) - 1) >> 20, " MiB, ",
        (limit_ - in_use_) >> 20, " MiB of the server's ", limit_ >> 20,
        " MiB are free (--max-decoded-mb); retry later, or send fewer or smaller frames"));
  }
  in_use_ += bytes;
  return absl::OkStatus();
}

void DecodeBudget::Give(int64_t bytes) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    in_use_ -= bytes;
  }
  // A large request's frames were freed as many blocks in the arenas of several threads, which
  // glibc keeps for reuse; handing their pages back keeps the RSS to what the server holds.
  if (bytes >= kTrimAfterBytes) malloc_trim(0);
}

}  // namespace vicx::server
