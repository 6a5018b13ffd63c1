// A large state loads: the reader's traversal limit is raised from the message size.
#include <gtest/gtest.h>

#include "snapshot/Snapshot.hpp"
#include "tests/snapshot/TestStates.hpp"

namespace grainfork {
namespace {

TEST(SnapshotLarge, TwoHundredThousandGrains) {
    constexpr std::size_t n = 200000;
    // 8 contacts per grain make the message (12 columns of n words + 4 of m words) larger than
    // Cap'n Proto's default traversal limit of 8 Mi words, so this fails unless it is raised.
    State s = test::sample_state(n, 21, 8);
    const std::size_t message_words = 12 * n + 4 * s.contacts.size();
    ASSERT_GT(message_words, std::size_t{8} << 20);
    const auto dir = test::scratch_dir("Large");
    save_snapshot(dir / "large.gfsnap", s, current_provenance());
    const Snapshot back = load_snapshot(dir / "large.gfsnap");
    EXPECT_EQ(back.state.particles.size(), n);
    EXPECT_EQ(back.state.contacts.size(), s.contacts.size());
    EXPECT_TRUE(back.state == s);
}

}  // namespace
}  // namespace grainfork
