#include "tests/snapshot/FixtureState.hpp"

#include <cstdint>

namespace grainfork::test {

namespace {
// A 32-bit LCG (Numerical Recipes constants) scaled to [-1, 1): exact integer arithmetic and one
// division by a power of two, so the values are the same on every IEEE-754 platform.
struct Lcg {
    std::uint32_t s;
    double next() {
        s = s * 1664525u + 1013904223u;
        return static_cast<double>(s) / 2147483648.0 - 1.0;
    }
};
}  // namespace

State fixture_state() {
    State s;
    s.box = Box{5.25, 4.125, 0.375};
    s.box_rate = Box{-1.0e-4, 2.5e-5, 0.011};
    Lcg rng{20240501u};
    Particles& p = s.particles;
    // storage order: ids 1..20 visited with stride 7 (mod 20), so storage != id order
    for (std::uint64_t k = 0; k < 20; ++k) {
        const std::uint64_t id = (k * 7) % 20 + 1;
        const std::uint64_t site = id - 1;
        const double r = (id % 2) ? 0.5833333333333334 : 0.4166666666666667;
        const double m = 3.141592653589793 * r * r;
        p.id.push_back(id);
        p.radius.push_back(r);
        p.mass.push_back(m);
        p.inertia.push_back(0.5 * m * r * r);
        const double sx = (static_cast<double>(site % 5) + 0.5) / 5.0 + 0.01 * rng.next();
        const double sy = (static_cast<double>(site / 5) + 0.5) / 4.0 + 0.01 * rng.next();
        p.x.push_back(s.box.lx * sx + s.box.xy * sy);
        p.y.push_back(s.box.ly * sy);
        p.vx.push_back(1e-4 * rng.next());
        p.vy.push_back(1e-4 * rng.next());
        p.omega.push_back(1e-3 * rng.next());
        p.fx.push_back(1e-2 * rng.next());
        p.fy.push_back(1e-2 * rng.next());
        p.torque.push_back(1e-3 * rng.next());
    }
    // lattice neighbours along x (id, id+1) and along y (id, id+5), the first 14, sorted
    for (std::uint64_t lo = 1; lo <= 20 && s.contacts.size() < 14; ++lo) {
        if (lo % 5 != 0) s.contacts.push_back({lo, lo + 1, 1e-3 * rng.next(), 1e-3 * rng.next()});
        if (lo + 5 <= 20 && s.contacts.size() < 14)
            s.contacts.push_back({lo, lo + 5, 1e-3 * rng.next(), 1e-3 * rng.next()});
    }
    s.contacts[3].sy = -0.0;
    s.step = 123456;
    s.time = 172.8384;
    s.strain = 0.0421;
    s.forces_valid = true;
    Dynamics& d = s.dynamics;
    d.law = HertzHistory::Params{2.5, 2.0, 50.0, 25.0, 0.5};
    d.dt = 1.4e-3;
    d.kinematics = Kinematics::Consistent;
    d.deformation.x = AxisDrive::stress(0.01, StressComponent::Pressure, 5.0, 0.2);
    d.deformation.y = AxisDrive::stress(0.01, StressComponent::Pressure, 5.0, 0.2);
    d.deformation.xy = AxisDrive::with_rate(1e-3);
    d.max_overlap_fraction = 0.3;
    s.protocol = ProtocolState{"shear", 2, 100000, 140.0, 0.0093, 3, 0.25};
    s.seed = 0x5eed1234abcdull;
    return s;
}

State fixture_state_v2() {
    State s = fixture_state();
    // rotation angles of both signs, an integer multiple of 2π away and a -0.0, in storage order
    Particles& p = s.particles;
    for (std::size_t k = 0; k < p.size(); ++k)
        p.theta.push_back(0.375 * (static_cast<double>(k) - 9.0) +
                          (k == 4 ? 12.566370614359172 : 0.0));
    p.theta[9] = -0.0;
    return s;
}

Provenance fixture_provenance_v2() {
    Provenance p = fixture_provenance();
    p.version = "0.2.0";
    p.note = "schema v2 compatibility fixture (rotation angles); never regenerate";
    return p;
}

Provenance fixture_provenance() {
    Provenance p;
    p.version = "0.1.0";
    p.git_commit = "fixture";
    p.compiler = "tests/snapshot/make_fixture.cpp";
    p.flags = "-O3 -DNDEBUG -ffp-contract=off -fno-fast-math";
    p.created_utc = "2026-01-01T00:00:00Z";
    p.parent_hash = "";
    p.config_hash = "c0ffee";
    p.note = "schema v1 compatibility fixture; never regenerate";
    return p;
}

}  // namespace grainfork::test
