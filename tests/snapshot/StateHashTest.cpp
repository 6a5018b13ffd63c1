// The state hash: covers every field, bitwise, and nothing of the provenance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <set>

#include "snapshot/Snapshot.hpp"
#include "tests/snapshot/TestStates.hpp"

namespace grainfork {
namespace {

using Mutation = std::pair<std::string, std::function<void(State&)>>;

/// The smallest change to a double: its last mantissa bit.
void nudge(double& v) {
    v = std::bit_cast<double>(std::bit_cast<std::uint64_t>(v) ^ 1u);
}

std::vector<Mutation> single_field_mutations() {
    std::vector<Mutation> m;
    auto add = [&](std::string name, std::function<void(State&)> f) {
        m.emplace_back(std::move(name), std::move(f));
    };
    add("particles.id", [](State& s) { std::swap(s.particles.id[2], s.particles.id[3]); });
    const std::pair<const char*, std::vector<double> Particles::*> cols[] = {
        {"radius", &Particles::radius},
        {"mass", &Particles::mass},
        {"inertia", &Particles::inertia},
        {"x", &Particles::x},
        {"y", &Particles::y},
        {"vx", &Particles::vx},
        {"vy", &Particles::vy},
        {"omega", &Particles::omega},
        {"fx", &Particles::fx},
        {"fy", &Particles::fy},
        {"torque", &Particles::torque}};
    for (const auto& [name, col] : cols) {
        add(std::string("particles.") + name + "[0]",
            [col = col](State& s) { nudge((s.particles.*col)[0]); });
        add(std::string("particles.") + name + "[last]",
            [col = col](State& s) { nudge((s.particles.*col).back()); });
    }
    add("particles: one more grain", [](State& s) { s.particles.add(100000, 0.5, 1.0, 1.0); });
    add("particles: storage order", [](State& s) {
        std::vector<std::size_t> perm(s.particles.size());
        for (std::size_t k = 0; k < perm.size(); ++k) perm[k] = k;
        std::swap(perm[0], perm[1]);
        s.particles.permute(perm);
    });
    for (const auto& [name, box] :
         {std::pair{"box", &State::box}, std::pair{"box_rate", &State::box_rate}}) {
        add(std::string(name) + ".lx", [box = box](State& s) { nudge((s.*box).lx); });
        add(std::string(name) + ".ly", [box = box](State& s) { nudge((s.*box).ly); });
        add(std::string(name) + ".xy", [box = box](State& s) { nudge((s.*box).xy); });
    }
    add("contacts.lo", [](State& s) { s.contacts[1].lo += 1; });
    add("contacts.hi", [](State& s) { s.contacts[1].hi += 1; });
    add("contacts.sx", [](State& s) { nudge(s.contacts[1].sx); });
    add("contacts.sy", [](State& s) { nudge(s.contacts[1].sy); });
    add("contacts: one fewer", [](State& s) { s.contacts.pop_back(); });
    add("step", [](State& s) { s.step += 1; });
    add("time", [](State& s) { nudge(s.time); });
    add("strain", [](State& s) { nudge(s.strain); });
    add("forces_valid", [](State& s) { s.forces_valid = !s.forces_valid; });
    // another law with the same parameter values (the sample state's law is Hooke/history)
    add("law.kind", [](State& s) {
        s.dynamics.law = HertzHistory::Params{2.5, 2.0, 50.0, 25.0, 0.5};
    });
    for_each_param(test::sample_state(2, 1).dynamics.law, [&](const ParamInfo& q, double) {
        const std::string key = q.key;
        add("law." + key, [key](State& s) {
            for_each_param(s.dynamics.law, [&](const ParamInfo& r, double& v) {
                if (key == r.key) nudge(v);
            });
        });
    });
    add("dt", [](State& s) { nudge(s.dynamics.dt); });
    add("kinematics", [](State& s) { s.dynamics.kinematics = Kinematics::Lammps; });
    add("max_overlap_fraction", [](State& s) { nudge(s.dynamics.max_overlap_fraction); });
    for (const auto& [axis, drive] :
         {std::pair{"x", &Deformation::x}, std::pair{"y", &Deformation::y},
          std::pair{"xy", &Deformation::xy}}) {
        const std::string a = std::string("deformation.") + axis;
        auto d = [drive = drive](State& s) -> AxisDrive& { return s.dynamics.deformation.*drive; };
        add(a + ".mode", [d](State& s) { d(s).mode = AxisDrive::Mode::Fixed; });
        add(a + ".rate", [d](State& s) { d(s).rate += 1.0; });
        add(a + ".target", [d](State& s) { d(s).target += 1.0; });
        add(a + ".component", [d](State& s) {
            d(s).component =
                d(s).component == StressComponent::XX ? StressComponent::YY : StressComponent::XX;
        });
        add(a + ".t_p", [d](State& s) { d(s).t_p += 1.0; });
        add(a + ".b_ref", [d](State& s) { d(s).b_ref += 1.0; });
        add(a + ".amplitude", [d](State& s) { d(s).amplitude += 1.0; });
        add(a + ".period", [d](State& s) { d(s).period += 1.0; });
        add(a + ".t0", [d](State& s) { d(s).t0 += 1.0; });
        add(a + ".ref", [d](State& s) { d(s).ref += 1.0; });
    }
    add("protocol.stage", [](State& s) { s.protocol.stage += "!"; });
    add("protocol.stage_index", [](State& s) { s.protocol.stage_index += 1; });
    add("protocol.stage_start_step", [](State& s) { s.protocol.stage_start_step += 1; });
    add("protocol.stage_start_time", [](State& s) { nudge(s.protocol.stage_start_time); });
    add("protocol.stage_start_strain", [](State& s) { nudge(s.protocol.stage_start_strain); });
    add("protocol.next_event", [](State& s) { s.protocol.next_event += 1; });
    add("protocol.aux", [](State& s) { nudge(s.protocol.aux); });
    add("seed", [](State& s) { s.seed ^= 1; });
    return m;
}

TEST(StateHash, EverySingleFieldChangesTheHash) {
    const State base = test::sample_state(30, 11);
    const std::string h0 = state_hash(base);
    ASSERT_EQ(h0.size(), 64u);
    std::set<std::string> seen{h0};
    for (const auto& [name, mutate] : single_field_mutations()) {
        State s = base;
        mutate(s);
        ASSERT_FALSE(bitwise_equal(s, base)) << name << " did not change the state";
        const std::string h = state_hash(s);
        EXPECT_NE(h, h0) << name;
        EXPECT_TRUE(seen.insert(h).second) << name << " collides with another mutation";
        // and the change survives a snapshot (when the mutated state is still consistent)
        std::vector<std::uint8_t> bytes;
        try {
            bytes = encode_snapshot(s, Provenance{});
        } catch (const Error&) {
            continue;
        }
        EXPECT_EQ(state_hash(decode_snapshot(bytes, "m").state), h) << name;
    }
}

TEST(StateHash, DistinguishesSignedZeroAndNanPayloads) {
    State a = test::sample_state(5, 1), b = a;
    a.time = 0.0;
    b.time = -0.0;
    EXPECT_NE(state_hash(a), state_hash(b));
    a.time = std::bit_cast<double>(0x7FF8000000000001ull);
    b.time = std::bit_cast<double>(0x7FF8000000000002ull);
    EXPECT_NE(state_hash(a), state_hash(b));
    b.time = a.time;
    EXPECT_EQ(state_hash(a), state_hash(b));  // same bits, same hash, although NaN != NaN
}

TEST(StateHash, IgnoresProvenance) {
    const State s = test::sample_state(25, 3);
    Provenance p1 = current_provenance(), p2;
    p2.note = "different";
    p2.parent_hash = "ff";
    const Snapshot a = decode_snapshot(encode_snapshot(s, p1), "a");
    const Snapshot b = decode_snapshot(encode_snapshot(s, p2), "b");
    EXPECT_EQ(state_hash(a.state), state_hash(b.state));
    EXPECT_EQ(state_hash(a.state), state_hash(s));
}

TEST(StateHash, IsTheSha256OfTheDocumentedEncoding) {
    // The empty default state: tag, then each field at its default. Spelled out here so that a
    // change of the encoding (which must come with a new tag) cannot pass unnoticed.
    const State s;
    const std::vector<std::uint8_t> bytes = canonical_state_bytes(s);
    const std::string tag = "grainfork.state.v1";
    ASSERT_GE(bytes.size(), tag.size() + 1);
    EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + tag.size()), tag);
    EXPECT_EQ(bytes[tag.size()], 0);
    // 12 empty columns, 2 boxes, empty contacts, step, time, strain, forces_valid, law (u32 +
    // 5 f64), dt, kinematics, 3 drives (2 u32 + 8 f64 each), max_overlap, stage (u64 + 0),
    // stage_index, stage_start_step, 2 f64, next_event, aux, seed
    const std::size_t expected = tag.size() + 1 + 12 * 8 + 6 * 8 + 8 + 8 + 8 + 8 + 1 + (4 + 5 * 8) +
                                 8 + 4 + 3 * (2 * 4 + 8 * 8) + 8 + 8 + 4 + 8 + 2 * 8 + 4 + 8 + 8;
    EXPECT_EQ(bytes.size(), expected);
    EXPECT_EQ(state_hash(s), "851c6d8062a0bca4627323a13d67ff8ca645ddd748acca3632214d004a45abbc");
}

// The rotation angles, when tracked, come last: a state without them (read from a schema-v1
// snapshot) keeps the hash its version gave it.
TEST(StateHash, TrackedRotationAnglesAreAppendedToTheEncoding) {
    State s;
    s.particles.add(1, 0.5, 1.0, 1.0);
    s.particles.add(2, 0.5, 3.0, 1.0);
    s.particles.theta = {0.25, -1.5};
    State u = s;
    u.particles.theta.clear();
    const std::vector<std::uint8_t> a = canonical_state_bytes(s), b = canonical_state_bytes(u);
    ASSERT_EQ(a.size(), b.size() + (8 + 5) + (8 + 2 * 8));
    EXPECT_TRUE(std::equal(b.begin(), b.end(), a.begin()));
    std::vector<std::uint8_t> tail;
    const auto put = [&](const void* p, std::size_t n) {
        tail.insert(tail.end(), static_cast<const std::uint8_t*>(p),
                    static_cast<const std::uint8_t*>(p) + n);
    };
    const std::uint64_t five = 5, two = 2;
    put(&five, 8);
    put("theta", 5);
    put(&two, 8);
    put(s.particles.theta.data(), 16);
    EXPECT_TRUE(std::equal(tail.begin(), tail.end(), a.begin() + static_cast<long>(b.size())));
    EXPECT_NE(state_hash(s), state_hash(u));
    State t = s;
    t.particles.theta[1] = std::nextafter(-1.5, 0.0);  // any bit of any angle changes the hash
    EXPECT_NE(state_hash(t), state_hash(s));
}

}  // namespace
}  // namespace grainfork
