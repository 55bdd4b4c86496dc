// The bytes of decoded frames the server holds at once, across the requests in flight.
//
// A request's frames are small on the wire and large decoded (a 3 KB PNG can hold a 1024 x 1024
// frame, 3 MB), so the admission limit alone does not bound memory. Each request reserves what
// its frames will take once decoded, computed from their headers before any is decoded, and
// gives it back when it ends; a reservation past the budget is refused with RESOURCE_EXHAUSTED.
// Giving back a large reservation returns the free heap pages to the system (malloc_trim), so
// the server's RSS does not stay at the high-water mark of its largest requests.
#pragma once

#include <cstdint>
#include <mutex>

#include "absl/status/statusor.h"

namespace vicx::server {

class DecodeBudget {
 public:
  explicit DecodeBudget(int64_t bytes) : limit_(bytes) {}
  DecodeBudget(const DecodeBudget&) = delete;
  DecodeBudget& operator=(const DecodeBudget&) = delete;

  // Bytes held until it is destroyed (or moved from); Grow adds to them.
  class Reservation {
   public:
    Reservation() = default;
    Reservation(Reservation&& o) noexcept : budget_(o.budget_), bytes_(o.bytes_) {
      o.budget_ = nullptr;
      o.bytes_ = 0;
    }
    Reservation& operator=(Reservation&& o) noexcept;
    ~Reservation();
    // RESOURCE_EXHAUSTED (and nothing added) when the budget has not `bytes` more.
    absl::Status Grow(int64_t bytes);
    int64_t bytes() const { return bytes_; }

   private:
    friend class DecodeBudget;
    DecodeBudget* budget_ = nullptr;
    int64_t bytes_ = 0;
  };

  absl::StatusOr<Reservation> Reserve(int64_t bytes);
  int64_t in_use() const;
  int64_t limit() const { return limit_; }

 private:
  absl::Status Take(int64_t bytes);
  void Give(int64_t bytes);

  static constexpr int64_t kTrimAfterBytes = int64_t(32) << 20;

  const int64_t limit_;
  mutable std::mutex mu_;
  int64_t in_use_ = 0;
};

}  // namespace vicx::server
