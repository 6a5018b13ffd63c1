// The checked-in schema-v1 fixture (tests/data/snapshot-v1.gfsnap) loads, field by field, with
// the state hash it had when it was written. The values below are literals on purpose: they
// must not follow any later change of the code that made the fixture.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>

#include "snapshot/Snapshot.hpp"
#include "tests/snapshot/FixtureState.hpp"
#include "tests/snapshot/TestStates.hpp"

namespace grainfork {
namespace {

const char* const kFixture = GRAINFORK_SOURCE_DIR "/tests/data/snapshot-v1.gfsnap";
const char* const kFixtureHash = "27d3168d0a4e2512b058c2bb3ffaf4fd6cb9cd9ea65ccf742dc9810d84800a1f";

// Written by tests/snapshot/FixtureState.cpp; printed as hex floats (exact).
constexpr std::uint64_t id[20] = {
    1, 8, 15, 2, 9, 16, 3, 10, 17, 4, 11, 18, 5, 12, 19, 6, 13, 20, 7, 14,
};
constexpr double radius[20] = {
    0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2, 0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2,
    0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2, 0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2,
    0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2, 0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2,
    0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2, 0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2,
    0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2, 0x1.2aaaaaaaaaaabp-1, 0x1.aaaaaaaaaaaabp-2,
};
constexpr double mass[20] = {
    0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1, 0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1,
    0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1, 0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1,
    0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1, 0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1,
    0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1, 0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1,
    0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1, 0x1.11aae99591078p+0, 0x1.1740afa84ad8ap-1,
};
constexpr double inertia[20] = {
    0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5, 0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5,
    0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5, 0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5,
    0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5, 0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5,
    0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5, 0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5,
    0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5, 0x1.747df6d2b0116p-3, 0x1.83d9d7862f108p-5,
};
constexpr double x[20] = {
    0x1.25faa4e4628f6p-1, 0x1.64b3aadc58a3dp+1, 0x1.3e945821e0ccep+2, 0x1.a3c4b5d469999p+0,
    0x1.e6acaed9efaep+1,  0x1.b609177efc29p-1,  0x1.5b69454d8e666p+1, 0x1.38b4f6ab487aep+2,
    0x1.efb86551b6666p+0, 0x1.e0355806fc7aep+1, 0x1.6b18aee28b852p-1, 0x1.76556df10199ap+1,
    0x1.2f31967be35c3p+2, 0x1.d82a2e2940a3ep+0, 0x1.03753d479e3d7p+2, 0x1.4e7968a8aa3d7p-1,
    0x1.6ddb6d22db333p+1, 0x1.4289fb1deee14p+2, 0x1.b8a8f81d97ae2p+0, 0x1.f8e86ce353852p+1,
};
constexpr double y[20] = {
    0x1.1a14c314ep-1,     0x1.93e05d4c0eb85p+0, 0x1.472db7fceb333p+1, 0x1.e6a561824f5c2p-2,
    0x1.8a5dc3618eb85p+0, 0x1.d0980740f2e15p+1, 0x1.f8a6b943d47aep-2, 0x1.824538a5c70a3p+0,
    0x1.cc62e06404ccdp+1, 0x1.02789027cb852p-1, 0x1.4a8e456366148p+1, 0x1.d1146b84d947bp+1,
    0x1.10da80488e148p-1, 0x1.44c65e9aa0f5dp+1, 0x1.d1ced209d6b85p+1, 0x1.8a24dc8218f5dp+0,
    0x1.47b69e2bc75c2p+1, 0x1.caa2a50778p+1,    0x1.8d2365bcb7ae1p+0, 0x1.480121f820f5dp+1,
};
constexpr double vx[20] = {
    -0x1.5f6c6a71de69bp-15, -0x1.bb46bc28f5c29p-15, -0x1.892a009d49518p-17, 0x1.c18aa2b6ae7d6p-16,
    -0x1.1dbff7b4a233ap-16, -0x1.9c24b25460aa7p-15, -0x1.5234a5d638866p-15, 0x1.9920d624dd2f2p-14,
    -0x1.1f0d694467382p-19, 0x1.71b909f559b3dp-14,  0x1.6ae56f0068db9p-20,  -0x1.a624e3e425aefp-15,
    0x1.ff01fe69ad42dp-15,  0x1.4426d51eb851fp-14,  0x1.18ba18adab9f6p-16,  -0x1.aea122d0e5604p-19,
    0x1.5e783141205bcp-16,  -0x1.3168b624dd2f2p-14, 0x1.a2fa93afb7e91p-14,  -0x1.dd34c809d4952p-15,
};
constexpr double vy[20] = {
    -0x1.1295dd7dbf488p-17, -0x1.2a61b2fb7e91p-14,  0x1.292e2b886594bp-14,  0x1.0727a7ef9db23p-19,
    0x1.9d1283886594bp-16,  -0x1.d32385e9e1b09p-15, -0x1.16573d9e83e43p-15, -0x1.81e5ed59b3d08p-14,
    -0x1.603224226809ep-14, -0x1.8959fd8793ddap-14, -0x1.80f5d8902de01p-14, -0x1.371c3c67381d8p-14,
    -0x1.7cb5674f0d845p-14, 0x1.4dd2e8adab9f6p-15,  -0x1.30eb48cb295eap-14, -0x1.50a7896872b02p-14,
    -0x1.384e2b81d7dcp-14,  -0x1.b0f19161e4f77p-15, -0x1.12f4ff79a6b51p-14, -0x1.1ca96ab020c4ap-14,
};
constexpr double omega[20] = {
    -0x1.4dac8f3b645a2p-12, -0x1.b4396d916872bp-15, -0x1.6ead69db22d0ep-12, 0x1.900a1c28f5c29p-14,
    -0x1.6be2e020c49bbp-12, -0x1.d6cdad4fdf3b6p-13, -0x1.76cdf83126e98p-12, -0x1.2a9f14083126fp-11,
    0x1.b153c2d0e5604p-13,  0x1.d7495f9db22d1p-12,  -0x1.a75d6820c49bbp-11, -0x1.afa8b0624dd2fp-13,
    0x1.5c64345a1cac1p-12,  0x1.46d93570a3d71p-11,  -0x1.155a943958106p-13, 0x1.e173f322d0e56p-11,
    -0x1.b0392f0a3d70ap-11, 0x1.c19eff7ced917p-14,  -0x1.3eaac34395811p-11, -0x1.4444d10624dd3p-12,
};
constexpr double fx[20] = {
    -0x1.aa4556a8f5c29p-8, -0x1.797b9770a3d71p-10, -0x1.9e7728428f5c3p-8, -0x1.f3815a70a3d71p-9,
    0x1.0cd74bc28f5c3p-10, 0x1.a7405e851eb85p-9,   0x1.cb1ae6a3d70a4p-10, 0x1.2643af947ae15p-8,
    -0x1.634474199999ap-8, -0x1.0fcb10d70a3d7p-9,  -0x1.0602a7f851eb8p-7, -0x1.0d8eabf0a3d71p-8,
    0x1.9410988f5c29p-10,  0x1.a1246dfae147bp-8,   0x1.c924baf0a3d71p-8,  -0x1.78e5d4428f5c3p-8,
    0x1.3ae918828f5c3p-7,  0x1.510143a3d70a4p-9,   0x1.37ef39f333333p-7,  -0x1.99097775c28f6p-8,
};
constexpr double fy[20] = {
    0x1.ac11bf28f5c29p-8,   -0x1.1f9c171eb851fp-9, 0x1.e9c976851eb85p-8,  0x1.0f660e3851eb8p-7,
    -0x1.b17619ccccccdp-8,  0x1.327117fae147bp-7,  0x1.633974999999ap-8,  -0x1.03398170a3d71p-10,
    -0x1.4a080e7ae147bp-9,  -0x1.fa6c70b851eb9p-9, -0x1.eccd45a3d70a4p-8, -0x1.ac4e871eb851fp-9,
    -0x1.749d9547ae148p-10, -0x1.41af794cccccdp-7, 0x1.64bf853d70a3ep-8,  -0x1.26d826c28f5c3p-8,
    0x1.043192e147ae1p-11,  -0x1.3d6d6e28f5c29p-9, 0x1.52463ba3d70a4p-8,  0x1.c23dec147ae15p-9,
};
constexpr double torque[20] = {
    0x1.4c2d7cbc6a7fp-13,   -0x1.1618a3ae147aep-12, 0x1.1fcd48e978d5p-11,   -0x1.abd8d86a7ef9ep-12,
    -0x1.777b45d2f1aap-13,  -0x1.e815ad7ced917p-11, 0x1.52658ef9db22dp-14,  -0x1.58477722d0e56p-12,
    -0x1.025d3545a1cacp-10, -0x1.f318a2bc6a7fp-11,  -0x1.0296bf624dd2fp-10, 0x1.de1f776c8b43ap-14,
    0x1.3a204276c8b44p-12,  0x1.750b7b3333333p-13,  0x1.9b0a283126e98p-15,  0x1.1373528f5c28fp-14,
    -0x1.f8edf9f3b645ap-12, -0x1.8b5d458d4fdf4p-11, -0x1.b3565aed91687p-11, 0x1.f487beccccccdp-11,
};
const ContactRecord contacts[14] = {
    {1, 2, 0x1.6639f5810624ep-11, 0x1.c4c50f4bc6a7fp-13},
    {1, 6, -0x1.b252cc4189375p-11, -0x1.755a6dcac0831p-12},
    {2, 3, 0x1.446484189374cp-15, 0x1.644f4a8b43958p-11},
    {2, 7, -0x1.d1a62f4395811p-11, -0x0p+0},
    {3, 4, -0x1.27d4595810625p-12, 0x1.8ffe3a147ae15p-12},
    {3, 8, -0x1.4844663d70a3ep-11, 0x1.1a7c78e560419p-13},
    {4, 5, -0x1.17315b645a1cbp-13, -0x1.ddff344dd2f1bp-11},
    {4, 9, -0x1.40a41ac083127p-13, -0x1.642411d70a3d7p-11},
    {5, 10, -0x1.3758a7ef9db23p-13, 0x1.3f50d1645a1cbp-11},
    {6, 7, -0x1.520b0a76c8b44p-11, -0x1.ad217620c49bbp-11},
    {6, 11, -0x1.733ec916872bp-12, 0x1.25e18f74bc6a8p-12},
    {7, 8, -0x1.69d43f4bc6a7fp-12, -0x1.7a0e2578d4fdfp-12},
    {7, 12, -0x1.47f89fbe76c8bp-16, -0x1.600c4f3f7ced9p-11},
    {8, 9, -0x1.5a46ebe76c8b4p-13, -0x1.5911d3e76c8b4p-13},
};

void expect_column(const std::vector<double>& got, const double (&want)[20], const char* name) {
    ASSERT_EQ(got.size(), 20u) << name;
    for (std::size_t i = 0; i < 20; ++i)
        EXPECT_EQ(std::bit_cast<std::uint64_t>(got[i]), std::bit_cast<std::uint64_t>(want[i]))
            << name << "[" << i << "]";
}

void expect_drive(const AxisDrive& d, AxisDrive::Mode mode, double rate, double target,
                  StressComponent c, double t_p, double b_ref) {
    EXPECT_EQ(d.mode, mode);
    EXPECT_EQ(d.rate, rate);
    EXPECT_EQ(d.target, target);
    EXPECT_EQ(d.component, c);
    EXPECT_EQ(d.t_p, t_p);
    EXPECT_EQ(d.b_ref, b_ref);
    EXPECT_EQ(d.amplitude, 0.0);
    EXPECT_EQ(d.period, 0.0);
    EXPECT_EQ(d.t0, 0.0);
    EXPECT_EQ(d.ref, 0.0);
}

TEST(SnapshotFixture, V1LoadsFieldByField) {
    const Snapshot snap = load_snapshot(kFixture);
    const State& s = snap.state;
    EXPECT_EQ(snap.schema_version, 1u);

    const Particles& p = s.particles;
    ASSERT_EQ(p.size(), 20u);
    for (std::size_t i = 0; i < 20; ++i) EXPECT_EQ(p.id[i], id[i]) << "id[" << i << "]";
    expect_column(p.radius, radius, "radius");
    expect_column(p.mass, mass, "mass");
    expect_column(p.inertia, inertia, "inertia");
    expect_column(p.x, x, "x");
    expect_column(p.y, y, "y");
    expect_column(p.vx, vx, "vx");
    expect_column(p.vy, vy, "vy");
    expect_column(p.omega, omega, "omega");
    expect_column(p.fx, fx, "fx");
    expect_column(p.fy, fy, "fy");
    expect_column(p.torque, torque, "torque");

    EXPECT_EQ(s.box, (Box{5.25, 4.125, 0.375}));
    EXPECT_EQ(s.box_rate, (Box{-1.0e-4, 2.5e-5, 0.011}));
    ASSERT_EQ(s.contacts.size(), 14u);
    for (std::size_t k = 0; k < 14; ++k) {
        EXPECT_EQ(s.contacts[k].lo, contacts[k].lo) << k;
        EXPECT_EQ(s.contacts[k].hi, contacts[k].hi) << k;
        EXPECT_EQ(std::bit_cast<std::uint64_t>(s.contacts[k].sx),
                  std::bit_cast<std::uint64_t>(contacts[k].sx))
            << k;
        EXPECT_EQ(std::bit_cast<std::uint64_t>(s.contacts[k].sy),
                  std::bit_cast<std::uint64_t>(contacts[k].sy))
            << k;
    }
    EXPECT_TRUE(std::signbit(s.contacts[3].sy) && s.contacts[3].sy == 0.0);

    EXPECT_EQ(s.step, 123456u);
    EXPECT_EQ(s.time, 172.8384);
    EXPECT_EQ(s.strain, 0.0421);
    EXPECT_TRUE(s.forces_valid);
    const Dynamics& d = s.dynamics;
    EXPECT_EQ(d.law, ContactLawSpec(HertzHistory::Params{2.5, 2.0, 50.0, 25.0, 0.5}));
    EXPECT_EQ(d.dt, 1.4e-3);
    EXPECT_EQ(d.kinematics, Kinematics::Consistent);
    expect_drive(d.deformation.x, AxisDrive::Mode::Stress, 0.0, 0.01, StressComponent::Pressure,
                 5.0, 0.2);
    expect_drive(d.deformation.y, AxisDrive::Mode::Stress, 0.0, 0.01, StressComponent::Pressure,
                 5.0, 0.2);
    expect_drive(d.deformation.xy, AxisDrive::Mode::Rate, 1e-3, 0.0, StressComponent::Pressure, 0.0,
                 0.0);
    EXPECT_EQ(d.max_overlap_fraction, 0.3);
    EXPECT_EQ(s.protocol, (ProtocolState{"shear", 2, 100000, 140.0, 0.0093, 3, 0.25}));
    EXPECT_EQ(s.seed, 0x5eed1234abcdull);

    const Provenance& prov = snap.provenance;
    EXPECT_EQ(prov.version, "0.1.0");
    EXPECT_EQ(prov.git_commit, "fixture");
    EXPECT_EQ(prov.compiler, "tests/snapshot/make_fixture.cpp");
    EXPECT_EQ(prov.flags, "-O3 -DNDEBUG -ffp-contract=off -fno-fast-math");
    EXPECT_EQ(prov.created_utc, "2026-01-01T00:00:00Z");
    EXPECT_EQ(prov.parent_hash, "");
    EXPECT_EQ(prov.config_hash, "c0ffee");
    EXPECT_EQ(prov.note, "schema v1 compatibility fixture; never regenerate");

    EXPECT_EQ(state_hash(s), kFixtureHash);
}

TEST(SnapshotFixture, GeneratorStillMakesTheFixtureState) {
    // The generator is kept so a fixture for a new schema version can be made the same way;
    // it must describe the checked-in state.
    EXPECT_EQ(state_hash(test::fixture_state()), kFixtureHash);
    EXPECT_TRUE(bitwise_equal(load_snapshot(kFixture).state, test::fixture_state()));
}

TEST(SnapshotFixture, ReencodingKeepsTheHash) {
    const Snapshot snap = load_snapshot(kFixture);
    const Snapshot again = decode_snapshot(encode_snapshot(snap.state, snap.provenance), "again");
    EXPECT_EQ(state_hash(again.state), kFixtureHash);
    EXPECT_EQ(again.schema_version, 1u);  // a version-1 state is written back as version 1
    EXPECT_FALSE(again.state.particles.tracks_theta());
}

// Schema version 2: the v1 fixture's state with rotation angles (tests/snapshot/FixtureState.cpp
// fixture_state_v2, written by grainfork 0.2.0).
const char* const kFixtureV2 = GRAINFORK_SOURCE_DIR "/tests/data/snapshot-v2.gfsnap";
const char* const kFixtureV2Hash =
    "0f9f1d3508ce46de157552671f2f491ed6392f12f7953ad7e0135a99f36b51b4";
constexpr double theta_v2[20] = {
    -0x1.b000000000000p+1, -0x1.8000000000000p+1,
    -0x1.5000000000000p+1, -0x1.2000000000000p+1,
    0x1.561fb54442d18p+3,  -0x1.8000000000000p+0,
    -0x1.2000000000000p+0, -0x1.8000000000000p-1,
    -0x1.8000000000000p-2, -0x0.0p+0,
    0x1.8000000000000p-2,  0x1.8000000000000p-1,
    0x1.2000000000000p+0,  0x1.8000000000000p+0,
    0x1.e000000000000p+0,  0x1.2000000000000p+1,
    0x1.5000000000000p+1,  0x1.8000000000000p+1,
    0x1.b000000000000p+1,  0x1.e000000000000p+1,
};

TEST(SnapshotFixture, V2LoadsWithTheRotationAngles) {
    const Snapshot snap = load_snapshot(kFixtureV2);
    EXPECT_EQ(snap.schema_version, 2u);
    ASSERT_TRUE(snap.state.particles.tracks_theta());
    expect_column(snap.state.particles.theta, theta_v2, "theta");
    EXPECT_TRUE(std::signbit(snap.state.particles.theta[9]));
    // everything else is the v1 fixture's state, field by field (its hash)
    State rest = snap.state;
    rest.particles.theta.clear();
    EXPECT_EQ(state_hash(rest), kFixtureHash);
    EXPECT_EQ(snap.provenance.version, "0.2.0");
    EXPECT_EQ(snap.provenance.note,
              "schema v2 compatibility fixture (rotation angles); never regenerate");
    EXPECT_EQ(state_hash(snap.state), kFixtureV2Hash);
    EXPECT_EQ(state_hash(test::fixture_state_v2()), kFixtureV2Hash);
    const Snapshot again = decode_snapshot(encode_snapshot(snap.state, snap.provenance), "again");
    EXPECT_EQ(again.schema_version, 2u);
    EXPECT_EQ(state_hash(again.state), kFixtureV2Hash);
}

}  // namespace
}  // namespace grainfork
