#include "service/seq_ranges.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

namespace pedonav::service {
namespace {

TEST(SeqRangesTest, InOrderSeqsAreOneRunWithNothingMissing) {
  SeqRanges seqs;
  EXPECT_TRUE(seqs.empty());
  for (std::int64_t seq = 0; seq < 1000; ++seq) seqs.insert(seq);
  std::int64_t count = -1;
  EXPECT_TRUE(seqs.missing(100, &count).empty());
  EXPECT_EQ(count, 0);
  EXPECT_EQ(seqs.max(), 999);
  EXPECT_TRUE(seqs.contains(0));
  EXPECT_TRUE(seqs.contains(999));
  EXPECT_FALSE(seqs.contains(1000));
}

TEST(SeqRangesTest, GapsAreListedFromTheFirstAndCountedInFull) {
  SeqRanges seqs;
  seqs.insert(3);
  seqs.insert(1'000'000'000'000);
  std::int64_t count = 0;
  const std::vector<std::int64_t> listed = seqs.missing(4, &count);
  EXPECT_EQ(listed, (std::vector<std::int64_t>{0, 1, 2, 4}));
  EXPECT_EQ(count, 1'000'000'000'000 - 1);
  seqs.insert(3);  // a repeat changes nothing
  seqs.missing(4, &count);
  EXPECT_EQ(count, 1'000'000'000'000 - 1);
}

// Any insertion order gives what a plain set of the same seqs gives.
TEST(SeqRangesTest, AgreesWithASetUnderRandomInsertion) {
  std::mt19937 random(7);
  std::uniform_int_distribution<std::int64_t> pick(0, 300);
  SeqRanges seqs;
  std::set<std::int64_t> expected;
  for (int i = 0; i < 400; ++i) {
    const std::int64_t seq = pick(random);
    seqs.insert(seq);
    expected.insert(seq);
    ASSERT_EQ(seqs.max(), *expected.rbegin());
    std::vector<std::int64_t> gaps;
    for (std::int64_t s = 0; s < *expected.rbegin(); ++s) {
      if (!expected.contains(s)) gaps.push_back(s);
    }
    std::int64_t count = 0;
    const std::vector<std::int64_t> listed = seqs.missing(1000, &count);
    ASSERT_EQ(listed, gaps) << "after inserting " << seq;
    ASSERT_EQ(count, static_cast<std::int64_t>(gaps.size()));
    for (std::int64_t s = 0; s <= 301; ++s) ASSERT_EQ(seqs.contains(s), expected.contains(s));
  }
}

}  // namespace
}  // namespace pedonav::service
