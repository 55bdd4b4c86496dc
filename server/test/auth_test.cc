#include "server/auth.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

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

TEST(Auth, TheMatchingTokenIsFoundAmongSeveral) {
  const std::vector<std::string> tokens = {"alpha-1", "beta-22", "gamma"};
  EXPECT_EQ(MatchingToken("Bearer alpha-1", tokens), 0);
  EXPECT_EQ(MatchingToken("Bearer beta-22", tokens), 1);
  EXPECT_EQ(MatchingToken("bearer gamma", tokens), 2);
  EXPECT_EQ(MatchingToken("Bearer beta-2", tokens), -1);
  EXPECT_EQ(MatchingToken("", tokens), -1);
  EXPECT_EQ(MatchingToken("Bearer alpha-1", {}), -1);
}

TEST(Auth, ThePeerHostIsThePeerWithoutItsPort) {
  EXPECT_EQ(PeerHost("ipv4:10.0.0.7:53412"), "ipv4:10.0.0.7");
  EXPECT_EQ(PeerHost("ipv6:[::1]:53412"), "ipv6:[::1]");
  EXPECT_EQ(PeerHost("ipv6:[fd00::2]:1"), "ipv6:[fd00::2]");
  EXPECT_EQ(PeerHost("unix:/tmp/sock"), "unix:/tmp/sock");
  EXPECT_EQ(PeerHost(""), "");
}

}  // namespace
}  // namespace vicx::server
