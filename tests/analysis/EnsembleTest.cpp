#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "analysis/Ensemble.hpp"
#include "analysis/Status.hpp"

namespace grainfork::analysis {
namespace {

// Hand-computed: {2, 4, 4, 4, 5, 5, 7, 9}: mean 40/8 = 5; squared deviations
// 9+1+1+1+0+0+4+16 = 32; sample variance 32/7; std sqrt(32/7) = 2.1380899352993950;
// standard error std/sqrt(8) = sqrt(4/7) = 0.7559289460184544.
TEST(Ensemble, HandComputedExample) {
    const std::vector<double> v{2, 4, 4, 4, 5, 5, 7, 9};
    const EnsembleStats s = summarize(v);
    EXPECT_EQ(s.count, 8u);
    EXPECT_DOUBLE_EQ(s.mean, 5.0);
    EXPECT_DOUBLE_EQ(s.stddev, 2.1380899352993950);
    EXPECT_DOUBLE_EQ(s.sem, 0.7559289460184544);
}

TEST(Ensemble, NaNEntriesAreIgnoredAndCounted) {
    const std::vector<double> v{kNaN, 2, 4, 4, kNaN, 4, 5, 5, 7, 9, kNaN};
    const EnsembleStats s = summarize(v);
    EXPECT_EQ(s.count, 8u);
    EXPECT_DOUBLE_EQ(s.mean, 5.0);
    EXPECT_DOUBLE_EQ(s.stddev, 2.1380899352993950);
}

TEST(Ensemble, SmallCounts) {
    const EnsembleStats none = summarize(std::vector<double>{kNaN, kNaN});
    EXPECT_EQ(none.count, 0u);
    EXPECT_TRUE(std::isnan(none.mean));
    const EnsembleStats one = summarize(std::vector<double>{kNaN, 3.5});
    EXPECT_EQ(one.count, 1u);
    EXPECT_DOUBLE_EQ(one.mean, 3.5);
    EXPECT_TRUE(std::isnan(one.stddev));
    EXPECT_TRUE(std::isnan(one.sem));
    // Infinity is not dropped: a blown-up realization must show.
    const EnsembleStats inf = summarize(std::vector<double>{1.0, INFINITY});
    EXPECT_EQ(inf.count, 2u);
    EXPECT_TRUE(std::isinf(inf.mean));
}

TEST(Ensemble, TwoPassIsAccurateForLargeOffsets) {
    // 1e9 + {1, 2, 3}: a one-pass Σx² formula loses the variance entirely; two-pass gives std 1.
    const std::vector<double> v{1e9 + 1, 1e9 + 2, 1e9 + 3};
    EXPECT_DOUBLE_EQ(summarize(v).stddev, 1.0);
}

TEST(Ensemble, GroupedByKey) {
    const std::vector<double> keys{0.3, 1e-4, 0.3, kNaN, 1e-4, 0.3};
    const std::vector<double> vals{1.0, 7.0, 2.0, 99.0, kNaN, 3.0};
    const auto g = summarize_by_key(keys, vals);
    ASSERT_EQ(g.size(), 2u);
    EXPECT_EQ(g[0].key, 1e-4);
    EXPECT_EQ(g[0].stats.count, 1u);
    EXPECT_DOUBLE_EQ(g[0].stats.mean, 7.0);
    EXPECT_EQ(g[1].key, 0.3);
    EXPECT_EQ(g[1].stats.count, 3u);
    EXPECT_DOUBLE_EQ(g[1].stats.mean, 2.0);
    EXPECT_DOUBLE_EQ(g[1].stats.stddev, 1.0);
    EXPECT_THROW(summarize_by_key(keys, std::vector<double>{1.0}), std::invalid_argument);
}

}  // namespace
}  // namespace grainfork::analysis
