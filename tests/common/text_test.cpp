// The shared text helpers: trimming and splitting as the INI, CSV and sweep readers rely on them.
#include <gtest/gtest.h>

#include "rstdem/common/text.hpp"

namespace rstdem {
namespace {

TEST(Text, TrimRemovesBlanksAndCrlfAtBothEndsOnly) {
  EXPECT_EQ(trim("  sigma_pre_Pa = 2000\r\n"), "sigma_pre_Pa = 2000");
  EXPECT_EQ(trim("\tvalue"), "value");
  EXPECT_EQ(trim("a b"), "a b");
  EXPECT_EQ(trim(" \t\r\n"), "");
  EXPECT_EQ(trim(""), "");
}

TEST(Text, SplitTrimmedKeepsEmptyAndTrailingPieces) {
  EXPECT_EQ(split_trimmed(" 1000, 2000 ,3000\r", ','), (std::vector<std::string>{"1000", "2000", "3000"}));
  // A missing value stays visible as an empty piece, so a reader can name it instead of shifting columns.
  EXPECT_EQ(split_trimmed("a,,b,", ','), (std::vector<std::string>{"a", "", "b", ""}));
  EXPECT_EQ(split_trimmed("one", ','), (std::vector<std::string>{"one"}));
  EXPECT_EQ(split_trimmed(";", ';'), (std::vector<std::string>{"", ""}));
  EXPECT_TRUE(split_trimmed("", ',').empty());
}

}  // namespace
}  // namespace rstdem
