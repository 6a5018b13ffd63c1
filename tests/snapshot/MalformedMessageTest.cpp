// Valid containers around messages that are wrong inside: every inconsistency is refused with
// the field named.
#include <capnp/message.h>
#include <capnp/serialize.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>

#include "snapshot/Snapshot.hpp"
#include "snapshot/grainfork.capnp.h"
#include "tests/TypedLaws.hpp"
#include "tests/snapshot/TestStates.hpp"

namespace grainfork {
namespace {

/// Decodes the message of `s` (by default the sample state) after `edit`, framed as a valid file;
/// returns the error.
std::string decode_edited(const std::function<void(schema::Snapshot::Builder)>& edit,
                          const State& s = test::sample_state(12, 7)) {
    const std::vector<std::uint8_t> msg = encode_snapshot_message(s, current_provenance());
    kj::Array<capnp::word> words = kj::heapArray<capnp::word>(msg.size() / 8);
    std::memcpy(words.begin(), msg.data(), msg.size());
    capnp::MallocMessageBuilder builder;
    capnp::initMessageBuilderFromFlatArrayCopy(words, builder);
    edit(builder.getRoot<schema::Snapshot>());
    const auto flat = capnp::messageToFlatArray(builder);
    const auto bytes = flat.asBytes();
    const auto file = frame_snapshot_message(
        std::span<const std::uint8_t>(bytes.begin(), bytes.size()), schema_version_of(s));
    try {
        decode_snapshot(file, "edited.gfsnap");
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

void expect_error(const std::function<void(schema::Snapshot::Builder)>& edit,
                  const std::string& part, const State& s = test::sample_state(12, 7)) {
    const std::string e = decode_edited(edit, s);
    EXPECT_NE(e.find("edited.gfsnap: "), std::string::npos) << e;
    EXPECT_NE(e.find(part), std::string::npos) << "expected \"" << part << "\" in: " << e;
}

TEST(SnapshotMalformedMessage, UneditedMessageDecodes) {
    EXPECT_EQ(decode_edited([](schema::Snapshot::Builder) {}), "");
}

TEST(SnapshotMalformedMessage, RotationAnglesOfWrongLength) {
    State s = test::sample_state(12, 7);
    s.particles.theta.assign(12, 0.5);
    EXPECT_EQ(decode_edited([](schema::Snapshot::Builder) {}, s), "");
    expect_error(
        [](schema::Snapshot::Builder r) { r.getState().getParticles().getTheta().initData(88); },
        "particles.theta holds 88 bytes, expected 12 values", s);
}

TEST(SnapshotMalformedMessage, ColumnOfWrongLength) {
    expect_error(
        [](schema::Snapshot::Builder r) { r.getState().getParticles().getVx().initData(8); },
        "particles.vx holds 8 bytes, expected 12 values");
    expect_error([](schema::Snapshot::Builder r) { r.getState().getParticles().setCount(13); },
                 "particles.id holds 96 bytes, expected 13 values");
    expect_error(
        [](schema::Snapshot::Builder r) { r.getState().getContacts().getSy().initData(3); },
        "contacts.sy holds 3 bytes");
    expect_error(
        [](schema::Snapshot::Builder r) {
            r.getState().getParticles().setCount(std::uint64_t{1} << 61);
        },
        "particles.id holds");
}

TEST(SnapshotMalformedMessage, UnknownEnumerants) {
    expect_error(
        [](schema::Snapshot::Builder r) {
            r.getState().getDynamics().getLaw().setKind(static_cast<schema::LawKind>(9));
        },
        "dynamics.law.kind has unknown value 9");
    expect_error(
        [](schema::Snapshot::Builder r) {
            r.getState().getDynamics().setKinematics(static_cast<schema::Kinematics>(5));
        },
        "dynamics.kinematics has unknown value 5");
    expect_error(
        [](schema::Snapshot::Builder r) {
            r.getState().getDynamics().getDeformation().getXy().setMode(
                static_cast<schema::DriveMode>(4));
        },
        "dynamics.deformation.xy.mode has unknown value 4");
    expect_error(
        [](schema::Snapshot::Builder r) {
            r.getState().getDynamics().getDeformation().getY().setComponent(
                static_cast<schema::StressComponent>(4));
        },
        "dynamics.deformation.y.component has unknown value 4");
    expect_error(
        [](schema::Snapshot::Builder r) {
            r.getState().getParticles().getOmega().setCoding(static_cast<schema::Coding>(7));
        },
        "particles.omega.coding has unknown value 7");
}

// The law's parameters in the message (docs/snapshot-format.md §2), for every registered law: a
// parameter named like a schema-v1 field is stored there, every other one in `params` by key.
template <class L>
class SnapshotLawParams : public ::testing::Test {};
TYPED_TEST_SUITE(SnapshotLawParams, test::AllLaws, test::LawName);

TYPED_TEST(SnapshotLawParams, ParamsListHoldsExactlyTheLawsOtherParameters) {
    using L = TypeParam;
    State s = test::sample_state(12, 7);
    s.dynamics.law = typename L::Params{};
    const std::vector<std::string> v1{"kn", "kt", "gamma_n", "gamma_t", "mu"};
    std::vector<std::string> listed;
    for (const auto& e : L::params)
        if (std::find(v1.begin(), v1.end(), e.info.key) == v1.end()) listed.push_back(e.info.key);
    EXPECT_EQ(decode_edited(
                  [&](schema::Snapshot::Builder r) {
                      auto list = r.getState().getDynamics().getLaw().getParams();
                      ASSERT_EQ(list.size(), listed.size());  // none for the schema-v1 laws
                      for (unsigned k = 0; k < list.size(); ++k)
                          EXPECT_EQ(std::string(list[k].getKey().cStr()), listed[k]);
                  },
                  s),
              "");
    // a parameter the law lacks is refused by name, and so is one of its own twice or missing
    expect_error(
        [&](schema::Snapshot::Builder r) {
            auto law = r.getState().getDynamics().getLaw();
            auto list = law.initParams(static_cast<unsigned>(listed.size() + 1));
            for (unsigned k = 0; k < listed.size(); ++k) {
                list[k].setKey(listed[k]);
                list[k].setValue(1.0);
            }
            list[static_cast<unsigned>(listed.size())].setKey("bogus");
        },
        std::string("dynamics.law.params: 'bogus' is not a parameter of law \"") + L::name, s);
    for (std::size_t drop = 0; drop < listed.size(); ++drop) {
        expect_error(
            [&](schema::Snapshot::Builder r) {
                auto list = r.getState().getDynamics().getLaw().initParams(
                    static_cast<unsigned>(listed.size() - 1));
                for (unsigned k = 0, o = 0; k < listed.size(); ++k)
                    if (k != drop) list[o++].setKey(listed[k]);
            },
            "needs '" + listed[drop] + "', which is missing", s);
        expect_error(
            [&](schema::Snapshot::Builder r) {
                auto list = r.getState().getDynamics().getLaw().initParams(
                    static_cast<unsigned>(listed.size() + 1));
                for (unsigned k = 0; k < listed.size(); ++k) list[k].setKey(listed[k]);
                list[static_cast<unsigned>(listed.size())].setKey(listed[drop]);
            },
            "'" + listed[drop] + "' appears twice", s);
    }
}

TEST(SnapshotMalformedMessage, AnyCodingDecodesAnyColumn) {
    // Readers accept every coding on every column, so a writer may choose per column.
    EXPECT_EQ(decode_edited([](schema::Snapshot::Builder r) {
                  auto p = r.getState().getParticles();
                  auto x = p.getX();
                  const auto data = x.getData();
                  const std::vector<std::uint8_t> shuffled(data.begin(), data.end());
                  // x written plain instead of shuffled: undo the shuffle by hand
                  const std::size_t n = shuffled.size() / 8;
                  for (std::size_t i = 0; i < n; ++i)
                      for (std::size_t k = 0; k < 8; ++k)
                          x.getData()[8 * i + k] = shuffled[k * n + i];
                  x.setCoding(schema::Coding::PLAIN);
              }),
              "");
}

TEST(SnapshotMalformedMessage, InconsistentStateIsRefused) {
    expect_error(
        [](schema::Snapshot::Builder r) {
            auto c = r.getState().getContacts();
            c.setCount(1);
            c.getLo().initData(8);
            c.getHiMinusLo().initData(8);  // hi == lo
            c.getSx().initData(8);
            c.getSy().initData(8);
        },
        "inconsistent state in snapshot: contact 0 (0, 0): lo must be below hi");
}

TEST(SnapshotMalformedMessage, StoredHashMustMatch) {
    expect_error([](schema::Snapshot::Builder r) { r.setStateHash(std::string(64, '0')); },
                 "state hash mismatch");
    // a value changed without updating the hash: caught
    expect_error([](schema::Snapshot::Builder r) { r.getState().setStep(1); },
                 "state hash mismatch");
}

TEST(SnapshotMalformedMessage, VersionsMustAgree) {
    expect_error([](schema::Snapshot::Builder r) { r.setSchemaVersion(0); },
                 "message says schema version 0, header 1");
    expect_error([](schema::Snapshot::Builder r) { r.disownState(); }, "no state in the message");
}

TEST(SnapshotMalformedMessage, GarbageMessage) {
    std::vector<std::uint8_t> junk(256);
    for (std::size_t i = 0; i < junk.size(); ++i) junk[i] = static_cast<std::uint8_t>(i * 37);
    try {
        decode_snapshot(frame_snapshot_message(junk, kSchemaVersion), "junk.gfsnap");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("junk.gfsnap: "), std::string::npos);
    }
}

}  // namespace
}  // namespace grainfork
