// The cell-list Verlet list against the O(N²) brute-force search (NeighborSearch::BruteForce)
// and against an independent image-by-image search written here: same touching pairs, and
// bitwise identical forces, torques and contact histories (the pair loop sums in id order, so
// the search method may change nothing at all). Square, tilted, flipped and maximally tilted
// cells.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <ostream>
#include <set>
#include <string>
#include <utility>

#include "TestPackings.hpp"
#include "engine/Simulation.hpp"

namespace grainfork {
namespace {

struct Geometry {
    const char* name;
    double strain;   ///< frictionless pre-shear (0.7 passes the flip at 0.5)
    bool half_tilt;  ///< then remap to tilt exactly +L_x/2
    std::uint64_t seed;
};

State make_state(const Geometry& g) {
    test::PackingSpec spec;
    spec.n = 256;
    spec.seed = g.seed;
    State s = test::dense_packing(spec);
    if (g.strain > 0.0) s = test::shear_to(std::move(s), g.strain);
    if (g.half_tilt) {
        Box to = s.box;
        to.xy = 0.5 * to.lx;
        for (std::size_t k = 0; k < s.particles.size(); ++k)
            s.box.remap(to, s.particles.x[k], s.particles.y[k]);
        s.box = to;
    }
    test::set_law(s, test::paper_params());
    return s;
}

/// Touching pairs (lo id, hi id) by trying the 9 neighbouring images of every pair explicitly,
/// independent of Box::minimum_image and of both engine searches.
std::set<std::pair<std::uint64_t, std::uint64_t>> touching_oracle(const State& s) {
    std::set<std::pair<std::uint64_t, std::uint64_t>> out;
    const Particles& p = s.particles;
    const Box& b = s.box;
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::size_t j = i + 1; j < p.size(); ++j) {
            double best = 1e300;
            for (int m = -1; m <= 1; ++m)
                for (int n = -1; n <= 1; ++n) {
                    const double dx = p.x[i] - p.x[j] + n * b.lx + m * b.xy;
                    const double dy = p.y[i] - p.y[j] + m * b.ly;
                    best = std::min(best, dx * dx + dy * dy);
                }
            const double rs = p.radius[i] + p.radius[j];
            if (best < rs * rs) out.insert(std::minmax(p.id[i], p.id[j]));
        }
    return out;
}

void PrintTo(const Geometry& g, std::ostream* os) {
    *os << g.name << " (pre-shear " << g.strain << (g.half_tilt ? ", tilt L_x/2" : "") << ")";
}

class NeighborSearchOracle : public ::testing::TestWithParam<Geometry> {};

TEST_P(NeighborSearchOracle, CellsEqualBruteForce) {
    const Geometry g = GetParam();
    const State s = make_state(g);
    SimulationOptions cells, brute;
    brute.search = NeighborSearch::BruteForce;
    Simulation a(s, cells), b(s, brute);
    const State& sa = a.state();
    const State& sb = b.state();
    EXPECT_TRUE(test::particles_bitwise_equal(sa.particles, sb.particles));
    EXPECT_TRUE(test::contacts_bitwise_equal(sa.contacts, sb.contacts));
    const auto oracle = touching_oracle(sa);
    std::set<std::pair<std::uint64_t, std::uint64_t>> found;
    for (const ContactRecord& c : sa.contacts) {
        EXPECT_LT(c.lo, c.hi);
        found.insert({c.lo, c.hi});
    }
    EXPECT_EQ(found.size(), sa.contacts.size()) << "duplicate contact records";
    EXPECT_EQ(found, oracle);
    EXPECT_GT(oracle.size(), s.particles.size()) << "packing not dense enough to be a test";
    const Observables oa = a.observe(), ob = b.observe();
    EXPECT_EQ(oa.contacts, oracle.size());
    EXPECT_TRUE(test::same_bits(oa.sxx, ob.sxx) && test::same_bits(oa.sxy, ob.sxy) &&
                test::same_bits(oa.syy, ob.syy));
}

// The search's two paths (one pass on one thread; count, then fill in place on a team) and
// the brute force build the same list: the same pairs in the same order, the same adjacency
// and key order.
TEST(NeighborList, OnePassAndTeamSearchesBuildTheSameList) {
    const State s = make_state(Geometry{"flipped", 0.7, false, 43});
    const Particles& p = s.particles;
    std::vector<std::uint32_t> by_id(p.size());
    for (std::uint32_t k = 0; k < by_id.size(); ++k) by_id[k] = k;
    std::sort(by_id.begin(), by_id.end(),
              [&](std::uint32_t a, std::uint32_t b) { return p.id[a] < p.id[b]; });
    auto built = [&](NeighborSearch search, int threads) {
        const int before = omp_get_max_threads();
        omp_set_num_threads(threads);
        NeighborList list(0.3, search);
        list.build(p, s.box, by_id);
        omp_set_num_threads(before);
        return list;
    };
    auto flat = [&](const NeighborList& l) {
        std::vector<std::uint32_t> v;
        for (const NeighborList::Pair& pr : l.pairs()) v.insert(v.end(), {pr.i, pr.j});
        v.push_back(0xffffffffu);
        for (std::size_t q = 0; q < p.size(); ++q)
            for (std::uint32_t e = l.adj_begin(q); e < l.adj_end(q); ++e) v.push_back(l.adj(e));
        v.push_back(0xffffffffu);
        v.insert(v.end(), l.key_order().begin(), l.key_order().end());
        return v;
    };
    const std::vector<std::uint32_t> one = flat(built(NeighborSearch::Cells, 1));
    EXPECT_EQ(flat(built(NeighborSearch::Cells, 2)), one);
    EXPECT_EQ(flat(built(NeighborSearch::BruteForce, 2)), one);
    EXPECT_GT(built(NeighborSearch::Cells, 1).pairs().size(), 2 * p.size());
}

INSTANTIATE_TEST_SUITE_P(Cells, NeighborSearchOracle,
                         ::testing::Values(Geometry{"square", 0.0, false, 41},
                                           Geometry{"tilted", 0.3, false, 42},
                                           Geometry{"flipped", 0.7, false, 43},
                                           Geometry{"half_tilt", 0.45, true, 44}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(NeighborSearch, ShearedRunThroughFlipBitwiseEqualToBruteForce) {
    // Friction on, simple shear with σ_yy control on L_y, across a cell flip: the two searches
    // must give bitwise the same trajectory, history included (both rebuild on the same skin
    // criterion; every build must find every pair within range).
    State s = make_state(Geometry{"run", 0.4, false, 45});
    s.dynamics.dt = 5e-3;
    s.dynamics.deformation.xy = AxisDrive::with_rate(0.05);
    {
        Simulation probe(s);
        s.dynamics.deformation.y =
            AxisDrive::stress(probe.stress_sample().yy, StressComponent::YY, 2.0, 1e-2);
    }
    SimulationOptions brute;
    brute.search = NeighborSearch::BruteForce;
    Simulation a(s), b(s, brute);
    bool flipped = false;
    for (int chunk = 0; chunk < 15; ++chunk) {
        ASSERT_TRUE(a.run(100));
        ASSERT_TRUE(b.run(100));
        ASSERT_TRUE(test::states_bitwise_equal(a.state(), b.state())) << "after chunk " << chunk;
        flipped = flipped || a.state().box.xy < 0.0;
    }
    EXPECT_TRUE(flipped) << "the run was meant to cross a flip";
    EXPECT_GT(a.neighbor_builds(), 3u);
    EXPECT_EQ(touching_oracle(a.state()).size(), a.state().contacts.size());
}

}  // namespace
}  // namespace grainfork
