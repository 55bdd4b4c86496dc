#include "server/auth.h"

#include <gtest/gtest.h>

namespace vicx::server {
namespace {

TEST(Auth, ConstantTimeEqualsComparesBytesAndLengths) {
  EXPECT_TRUE(ConstantTimeEquals("", ""));
  EXPECT_TRUE(ConstantTimeEquals("s3cret", "s3cret"));
  EXPECT_FALSE(ConstantTimeEquals("s3cret", "s3cre"));
  EXPECT_FALSE(ConstantTimeEquals("s3cre", "s3cret"));
  EXPECT_FALSE(ConstantTimeEquals("s3cret", "S3cret"));
  EXPECT_FALSE(ConstantTimeEquals("s3cret", "s3creu"));
  EXPECT_FALSE(ConstantTimeEquals(std::string("a\0b", 3), std::string("a\0c", 3)));
  // A shorter string padded with what the comparison pads with must still differ.
  EXPECT_FALSE(ConstantTimeEquals(std::string("ab\0", 3), "ab"));
}

TEST(Auth, BearerTokenNeedsTheSchemeAndTheExactToken) {
  EXPECT_TRUE(BearerTokenMatches("Bearer tok-123", "tok-123"));
  EXPECT_TRUE(BearerTokenMatches("bearer tok-123", "tok-123"));
  EXPECT_FALSE(BearerTokenMatches("tok-123", "tok-123"));
  EXPECT_FALSE(BearerTokenMatches("Basic tok-123", "tok-123"));
  EXPECT_FALSE(BearerTokenMatches("Bearer tok-12", "tok-123"));
  EXPECT_FALSE(BearerTokenMatches("Bearer tok-1234", "tok-123"));
  EXPECT_FALSE(BearerTokenMatches("Bearer ", ""));  // an empty configured token never matches
  EXPECT_FALSE(BearerTokenMatches("", "tok"));
}

}  // namespace
}  // namespace vicx::server
