// The decoded-frames budget: reservations add up, grow, are refused past the limit with the
// figures named, and give their bytes back when they end or are moved over.
#include "server/decode_budget.h"

#include <gtest/gtest.h>

#include <utility>

namespace vicx::server {
namespace {

TEST(DecodeBudget, ReservationsAddUpAndAreGivenBack) {
  DecodeBudget budget(10 << 20);
  {
    auto a = budget.Reserve(4 << 20);
    ASSERT_TRUE(a.ok()) << a.status();
    auto b = budget.Reserve(6 << 20);
    ASSERT_TRUE(b.ok()) << b.status();
    EXPECT_EQ(budget.in_use(), 10 << 20);
    auto c = budget.Reserve(1);
    EXPECT_EQ(c.status().code(), absl::StatusCode::kResourceExhausted);
    EXPECT_NE(c.status().message().find("of the server's 10 MiB"), absl::string_view::npos)
        << c.status();
    EXPECT_NE(c.status().message().find("--max-decoded-mb"), absl::string_view::npos);
    EXPECT_EQ(budget.in_use(), 10 << 20) << "a refused reservation takes nothing";
    // Moving one over another gives the overwritten one's bytes back.
    *a = std::move(*b);
    EXPECT_EQ(budget.in_use(), 6 << 20);
    EXPECT_EQ(a->bytes(), 6 << 20);
    EXPECT_EQ(b->bytes(), 0);
    // Growing is refused past the limit and adds nothing then.
    EXPECT_TRUE(a->Grow(3 << 20).ok());
    EXPECT_EQ(a->bytes(), 9 << 20);
    EXPECT_EQ(a->Grow(2 << 20).code(), absl::StatusCode::kResourceExhausted);
    EXPECT_EQ(budget.in_use(), 9 << 20);
  }
  EXPECT_EQ(budget.in_use(), 0);
  DecodeBudget::Reservation empty;
  EXPECT_FALSE(empty.Grow(1).ok());
  EXPECT_FALSE(budget.Reserve(-1).ok());
}

}  // namespace
}  // namespace vicx::server
