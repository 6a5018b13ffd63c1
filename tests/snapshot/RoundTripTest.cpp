// load(save(s)) == s, bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "snapshot/Snapshot.hpp"
#include "tests/TypedLaws.hpp"
#include "tests/snapshot/TestStates.hpp"

namespace grainfork {
namespace {

using test::bits_to_double;
using test::sample_state;

Provenance some_provenance() {
    Provenance p = current_provenance();
    p.parent_hash = std::string(64, 'a');
    p.config_hash = "0123abcd";
    p.note = "round trip \xce\xb3 test";  // UTF-8 survives
    return p;
}

TEST(SnapshotRoundTrip, EqualAfterEncodeDecode) {
    for (std::size_t n : {0u, 1u, 7u, 8u, 9u, 100u, 1001u})
        for (bool angles : {false, true}) {
            State s = sample_state(n, n + 3);
            // the rotation angles, tracked: schema version 2; not tracked: version 1
            if (angles)
                for (std::size_t k = 0; k < n; ++k)
                    s.particles.theta.push_back(0.01 * static_cast<double>(k) - 3.0);
            const Provenance prov = some_provenance();
            const Snapshot back = decode_snapshot(encode_snapshot(s, prov), "mem");
            EXPECT_TRUE(back.state == s) << "n = " << n;
            EXPECT_TRUE(bitwise_equal(back.state, s)) << "n = " << n;
            EXPECT_EQ(back.provenance, prov);
            EXPECT_EQ(back.schema_version, angles && n > 0 ? 2u : 1u) << "n = " << n;
        }
    EXPECT_EQ(kSchemaVersion, 2u);
}

TEST(SnapshotRoundTrip, DefaultStateRoundTrips) {
    const State s;
    const Snapshot back = decode_snapshot(encode_snapshot(s, Provenance{}), "mem");
    EXPECT_TRUE(back.state == s);
    EXPECT_EQ(back.provenance, Provenance{});
}

TEST(SnapshotRoundTrip, SpecialDoublesKeepTheirBits) {
    State s = sample_state(40, 5);
    const double specials[] = {
        -0.0,
        std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity(),
        bits_to_double(0x7FF8000000000000ull),  // quiet NaN
        bits_to_double(0x7FF80000DEADBEEFull),  // quiet NaN with a payload
        bits_to_double(0xFFF8000000000123ull),  // negative NaN with a payload
        bits_to_double(0x7FF0000000000001ull),  // signalling NaN
        std::numeric_limits<double>::denorm_min(),
        -std::numeric_limits<double>::max(),
    };
    Particles& p = s.particles;
    std::size_t k = 0;
    for (auto* col : {&p.radius, &p.mass, &p.inertia, &p.x, &p.y, &p.vx, &p.vy, &p.omega, &p.fx,
                      &p.fy, &p.torque})
        for (double v : specials) (*col)[k++ % p.size()] = v;
    s.contacts[0].sx = specials[4];
    s.contacts[1].sy = -0.0;
    s.time = specials[6];
    s.strain = -0.0;
    s.box.xy = specials[5];
    s.dynamics.deformation.xy.ref = specials[4];
    s.protocol.aux = -0.0;
    const Snapshot back = decode_snapshot(encode_snapshot(s, Provenance{}), "mem");
    EXPECT_TRUE(bitwise_equal(back.state, s));
    EXPECT_EQ(state_hash(back.state), state_hash(s));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back.state.time), 0x7FF0000000000001ull);
    EXPECT_TRUE(std::signbit(back.state.strain));
}

TEST(SnapshotRoundTrip, SparseAndUnorderedIds) {
    State s = sample_state(50, 9);
    // ids far apart (not dense), contacts renamed to match
    for (auto& id : s.particles.id) id = id * 1000003ull + (1ull << 40);
    for (auto& c : s.contacts) {
        c.lo = c.lo * 1000003ull + (1ull << 40);
        c.hi = c.hi * 1000003ull + (1ull << 40);
    }
    const Snapshot back = decode_snapshot(encode_snapshot(s, Provenance{}), "mem");
    EXPECT_TRUE(back.state == s);
}

// Every registered law round-trips with every parameter off its default, and the state hash
// tells laws apart even when their parameter values coincide.
template <class L>
class SnapshotRoundTripLaw : public ::testing::Test {};
TYPED_TEST_SUITE(SnapshotRoundTripLaw, test::AllLaws, test::LawName);

TYPED_TEST(SnapshotRoundTripLaw, EveryParameterSurvives) {
    using L = TypeParam;
    State s = sample_state(10, 3);
    typename L::Params p{};
    for (const auto& e : L::params) {  // a distinct value inside the allowed range
        double& v = p.*e.field;
        v = std::min(e.info.max, 0.7 * v + 0.013 * static_cast<double>(&e - L::params.data() + 1));
    }
    s.dynamics.law = p;
    const Snapshot back = decode_snapshot(encode_snapshot(s, Provenance{}), "mem");
    EXPECT_TRUE(back.state == s);
    EXPECT_EQ(state_hash(back.state), state_hash(s));
    Laws::for_each([&](auto other) {  // the same values under another law hash differently
        using O = typename decltype(other)::type;
        if constexpr (!std::is_same_v<O, L>) {
            State t = s;
            ContactLawSpec o = typename O::Params{};
            for_each_param(o, [&](const ParamInfo& q, double& v) {
                for_each_param(s.dynamics.law, [&](const ParamInfo& r, double w) {
                    if (std::string(q.key) == r.key) v = w;
                });
            });
            t.dynamics.law = o;
            EXPECT_NE(state_hash(t), state_hash(s)) << O::name;
        }
    });
}

TEST(SnapshotRoundTrip, AllEnumValues) {
    State s = sample_state(10, 2);
    for (const std::string& law : law_names())
        for (Kinematics kin : {Kinematics::Lammps, Kinematics::Consistent})
            for (AxisDrive::Mode m : {AxisDrive::Mode::Fixed, AxisDrive::Mode::Rate,
                                      AxisDrive::Mode::Stress, AxisDrive::Mode::Oscillate})
                for (StressComponent c : {StressComponent::XX, StressComponent::YY,
                                          StressComponent::Pressure, StressComponent::Shear}) {
                    s.dynamics.law = law_spec(law, "law");
                    s.dynamics.kinematics = kin;
                    s.dynamics.deformation.y.mode = m;
                    s.dynamics.deformation.xy.component = c;
                    const Snapshot back = decode_snapshot(encode_snapshot(s, Provenance{}), "m");
                    EXPECT_TRUE(back.state == s);
                }
}

TEST(SnapshotRoundTrip, SaveLoadFile) {
    const auto dir = test::scratch_dir("SaveLoadFile");
    const State s = sample_state(300, 4);
    const Provenance prov = some_provenance();
    save_snapshot(dir / "a.gfsnap", s, prov);
    const Snapshot back = load_snapshot(dir / "a.gfsnap");
    EXPECT_TRUE(bitwise_equal(back.state, s));
    EXPECT_EQ(back.provenance, prov);
    // encoding is deterministic: the same state and provenance give the same bytes
    EXPECT_EQ(test::read_bytes(dir / "a.gfsnap"), encode_snapshot(s, prov));
}

TEST(SnapshotRoundTrip, EveryZstdLevelDecodes) {
    const State s = sample_state(500, 8);
    for (int level : {-5, 1, 3, 9, 19}) {
        EncodeOptions o;
        o.zstd_level = level;
        EXPECT_TRUE(bitwise_equal(decode_snapshot(encode_snapshot(s, {}, o), "m").state, s));
    }
}

TEST(SnapshotRoundTrip, PlainColumnsDecodeToo) {
    State s = sample_state(333, 12);
    s.particles.x[5] = -0.0;
    EncodeOptions o;
    o.shuffle = false;
    const auto plain = encode_snapshot(s, Provenance{}, o);
    EXPECT_TRUE(bitwise_equal(decode_snapshot(plain, "plain").state, s));
    EXPECT_GT(plain.size(), encode_snapshot(s, Provenance{}).size());
}

TEST(SnapshotRoundTrip, InconsistentStatesAreRefusedOnSave) {
    const State good = sample_state(20, 1);
    auto refused = [](const State& s, const std::string& what) {
        try {
            encode_snapshot(s, Provenance{});
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
            return;
        }
        ADD_FAILURE() << "accepted a state with " << what;
    };
    State s = good;
    s.particles.vx.pop_back();
    refused(s, "particles.vx has 19 entries");
    s = good;
    s.particles.id[3] = s.particles.id[4];
    refused(s, "occurs twice");
    s = good;
    std::swap(s.contacts[0], s.contacts[1]);
    refused(s, "sorted");
    s = good;
    s.contacts.back().hi = 999;
    refused(s, "not there");
    s = good;
    std::swap(s.contacts[0].lo, s.contacts[0].hi);
    refused(s, "lo must be below hi");
}

TEST(SnapshotRoundTrip, ProvenanceDefaultsComeFromTheBuild) {
    const Provenance p = current_provenance();
    EXPECT_FALSE(p.version.empty());
    EXPECT_FALSE(p.git_commit.empty());
    EXPECT_FALSE(p.compiler.empty());
    EXPECT_NE(p.flags.find("-ffp-contract=off"), std::string::npos);
    ASSERT_EQ(p.created_utc.size(), 20u);
    EXPECT_EQ(p.created_utc.back(), 'Z');
}

}  // namespace
}  // namespace grainfork
