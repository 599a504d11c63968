#include "atlasgs/util/strings.h"

#include <gtest/gtest.h>

namespace atlasgs {
namespace {

TEST(Strings, JoinFirstListsAFewAndMarksTheRest) {
  EXPECT_EQ(JoinFirst({}, 3), "");
  EXPECT_EQ(JoinFirst({"a"}, 3), "a");
  EXPECT_EQ(JoinFirst({"a", "b", "c"}, 3), "a, b, c");
  EXPECT_EQ(JoinFirst({"a", "b", "c", "d"}, 3), "a, b, c, ...");
  EXPECT_EQ(JoinFirst({"a", "b"}, 0), ", ...");
}

}  // namespace
}  // namespace atlasgs
