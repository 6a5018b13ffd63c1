#include "snapshot/Snapshot.hpp"

#include <capnp/message.h>
#include <capnp/serialize.h>
#include <zstd.h>
#include <zstd_errors.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>

#include "engine/Error.hpp"
#include "grainfork/BuildInfo.hpp"
#include "io/AtomicFile.hpp"
#include "io/Sha256.hpp"
#include "io/UtcTime.hpp"
#include "snapshot/Shuffle.hpp"
#include "snapshot/grainfork.capnp.h"

namespace grainfork {

namespace {

// ---------------------------------------------------------------------------------------------
// Container: magic, header, one zstd frame (docs/snapshot-format.md §2).

// PNG-style magic: the high byte catches 7-bit transfers, the newline catches line-ending
// translation, and the letters let `head -c 8` tell a human what the file is.
constexpr std::array<std::uint8_t, 8> kMagic = {0x89, 'G', 'F', 'S', 'N', 'A', 'P', '\n'};
constexpr std::uint32_t kHeaderBytes = 32;
constexpr std::uint32_t kMaxHeaderBytes = 4096;
// No zstd block expands by more than this (an RLE block: 4 bytes for up to 128 KiB), so a
// header claiming more is corrupt; checked before allocating the output.
constexpr std::uint64_t kMaxZstdRatio = 32768;

std::uint32_t get_u32(const std::uint8_t* p) {
    std::uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
}
std::uint64_t get_u64(const std::uint8_t* p) {
    std::uint64_t v;
    std::memcpy(&v, p, 8);
    return v;
}
void put_u32(std::uint8_t* p, std::uint32_t v) {
    std::memcpy(p, &v, 4);
}
void put_u64(std::uint8_t* p, std::uint64_t v) {
    std::memcpy(p, &v, 8);
}

/// First four bytes of SHA-256 over the header before the check word, little-endian.
std::uint32_t header_check(const std::uint8_t* header, std::uint32_t header_bytes) {
    Sha256 h;
    h.update(header, header_bytes - 4);
    const auto d = h.finish();
    return get_u32(d.data());
}

struct ZstdCCtxFree {
    void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};
struct ZstdDCtxFree {
    void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
};

// One context per thread, reused: creating one costs more than compressing a small state.
ZSTD_CCtx* cctx() {
    thread_local std::unique_ptr<ZSTD_CCtx, ZstdCCtxFree> c(ZSTD_createCCtx());
    if (!c) throw std::bad_alloc();
    return c.get();
}
ZSTD_DCtx* dctx() {
    thread_local std::unique_ptr<ZSTD_DCtx, ZstdDCtxFree> c(ZSTD_createDCtx());
    if (!c) throw std::bad_alloc();
    return c.get();
}

void zstd_check(std::size_t rc, const char* what) {
    if (ZSTD_isError(rc))
        throw Error(std::string("snapshot: zstd ") + what + " failed: " + ZSTD_getErrorName(rc));
}

/// Frames the message given as consecutive chunks (total `total` bytes).
std::vector<std::uint8_t> frame_chunks(std::span<const std::span<const std::uint8_t>> chunks,
                                       std::size_t total, std::uint32_t version, int level) {
    // Compress into a per-thread scratch buffer (sized for the worst case, reused so its pages
    // are not faulted in and zeroed on every call), then copy out the exact bytes.
    thread_local std::vector<std::uint8_t> scratch;
    const std::size_t bound = kHeaderBytes + ZSTD_compressBound(total);
    if (scratch.size() < bound) scratch.resize(bound);
    std::uint8_t* h = scratch.data();
    std::memcpy(h, kMagic.data(), kMagic.size());
    put_u32(h + 8, version);
    put_u32(h + 12, kHeaderBytes);
    put_u64(h + 16, total);
    put_u32(h + 24, 0);  // reserved
    put_u32(h + 28, header_check(h, kHeaderBytes));

    ZSTD_CCtx* c = cctx();
    zstd_check(ZSTD_CCtx_reset(c, ZSTD_reset_session_and_parameters), "reset");
    zstd_check(ZSTD_CCtx_setParameter(c, ZSTD_c_compressionLevel, level), "level");
    zstd_check(ZSTD_CCtx_setParameter(c, ZSTD_c_checksumFlag, 1), "checksum flag");
    zstd_check(ZSTD_CCtx_setParameter(c, ZSTD_c_contentSizeFlag, 1), "content size flag");
    zstd_check(ZSTD_CCtx_setPledgedSrcSize(c, total), "pledged size");
    ZSTD_outBuffer ob{scratch.data() + kHeaderBytes, bound - kHeaderBytes, 0};
    for (const auto& chunk : chunks) {
        ZSTD_inBuffer ib{chunk.data(), chunk.size(), 0};
        while (ib.pos < ib.size)
            zstd_check(ZSTD_compressStream2(c, &ob, &ib, ZSTD_e_continue), "compress");
    }
    ZSTD_inBuffer none{nullptr, 0, 0};
    for (;;) {
        const std::size_t left = ZSTD_compressStream2(c, &ob, &none, ZSTD_e_end);
        zstd_check(left, "compress");
        if (left == 0) break;
    }
    std::vector<std::uint8_t> out(
        scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(kHeaderBytes + ob.pos));
    if (scratch.size() > (std::size_t{16} << 20))
        std::vector<std::uint8_t>().swap(scratch);  // keep only small ones
    return out;
}

// ---------------------------------------------------------------------------------------------
// What a file that is not a snapshot looks like, for the error message.

bool looks_textual(std::span<const std::uint8_t> b) {
    const std::size_t n = std::min<std::size_t>(b.size(), 4096);
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint8_t c = b[i];
        if (c == 0 || (c < 0x20 && c != '\n' && c != '\r' && c != '\t' && c != '\f')) return false;
    }
    return n > 0;
}

std::string describe_foreign(std::span<const std::uint8_t> b) {
    auto starts = [&](std::initializer_list<std::uint8_t> m) {
        return b.size() >= m.size() && std::equal(m.begin(), m.end(), b.begin());
    };
    if (starts({0x28, 0xB5, 0x2F, 0xFD})) return "a bare zstd stream without a snapshot header";
    if (starts({0x1F, 0x8B})) return "gzip-compressed data";
    if (starts({'P', 'K', 0x03, 0x04})) return "a zip archive";
    if (b.size() >= 262 && std::memcmp(b.data() + 257, "ustar", 5) == 0)
        return "a tar archive (for a grainfork archive use 'grainfork archive')";
    if (starts({0x89, 'H', 'D', 'F'})) return "an HDF5 file";
    if (!looks_textual(b)) return "binary data of unknown kind";
    const std::string head(reinterpret_cast<const char*>(b.data()),
                           std::min<std::size_t>(b.size(), 4096));
    auto has = [&](const char* s) { return head.find(s) != std::string::npos; };
    if (has("ITEM: TIMESTEP")) return "a LAMMPS dump file";
    if (has("LAMMPS") || has("xlo xhi") || has(" atoms\n") || has("\nAtoms")) {
        return "a LAMMPS data file";
    }
    const auto first = head.find_first_not_of(" \t\r\n");
    if (first != std::string::npos && (head[first] == '{' || head[first] == '['))
        return head[first] == '[' && has("=") ? "a text file (TOML?)" : "a JSON text file";
    return "a text file";
}

std::string not_a_snapshot(const std::string& name, std::span<const std::uint8_t> b) {
    return name + ": not a grainfork snapshot (bad magic; this looks like " + describe_foreign(b) +
           ")";
}

// ---------------------------------------------------------------------------------------------
// Structural consistency, checked on both sides so that save and load accept the same states.

std::optional<std::string> structure_problem(const State& s) {
    const Particles& p = s.particles;
    const std::size_t n = p.id.size();
    const std::pair<const char*, std::size_t> sizes[] = {
        {"radius", p.radius.size()}, {"mass", p.mass.size()},    {"inertia", p.inertia.size()},
        {"x", p.x.size()},           {"y", p.y.size()},          {"vx", p.vx.size()},
        {"vy", p.vy.size()},         {"omega", p.omega.size()},  {"fx", p.fx.size()},
        {"fy", p.fy.size()},         {"torque", p.torque.size()}};
    for (const auto& [field, size] : sizes)
        if (size != n)
            return "particles." + std::string(field) + " has " + std::to_string(size) +
                   " entries but particles.id has " + std::to_string(n);
    if (p.tracks_theta() && p.theta.size() != n)
        return "particles.theta has " + std::to_string(p.theta.size()) +
               " entries but particles.id has " + std::to_string(n) + " (0: not tracked)";

    // Membership test for ids: a bitmap when ids are dense (the usual 1..N in any storage
    // order), else a sorted copy.
    std::uint64_t max_id = 0;
    for (std::uint64_t id : p.id) max_id = std::max(max_id, id);
    std::vector<bool> bitmap;
    std::vector<std::uint64_t> sorted;
    const bool dense = n > 0 && max_id <= 8 * static_cast<std::uint64_t>(n) + 64;
    if (dense) {
        bitmap.assign(static_cast<std::size_t>(max_id) + 1, false);
        for (std::uint64_t id : p.id) {
            if (bitmap[id]) return "particle id " + std::to_string(id) + " occurs twice";
            bitmap[id] = true;
        }
    } else {
        sorted = p.id;
        std::sort(sorted.begin(), sorted.end());
        const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
        if (dup != sorted.end()) return "particle id " + std::to_string(*dup) + " occurs twice";
    }
    auto present = [&](std::uint64_t id) {
        if (dense) return id <= max_id && bitmap[id];
        return std::binary_search(sorted.begin(), sorted.end(), id);
    };
    auto where = [&](std::size_t k) {  // built only for the message
        const ContactRecord& c = s.contacts[k];
        return "contact " + std::to_string(k) + " (" + std::to_string(c.lo) + ", " +
               std::to_string(c.hi) + ")";
    };
    for (std::size_t k = 0; k < s.contacts.size(); ++k) {
        const ContactRecord& c = s.contacts[k];
        if (c.lo >= c.hi) return where(k) + ": lo must be below hi";
        if (k > 0) {
            const ContactRecord& q = s.contacts[k - 1];
            if (q.lo > c.lo || (q.lo == c.lo && q.hi >= c.hi))
                return where(k) + ": contacts must be sorted by (lo, hi) without repeats";
        }
        if (!present(c.lo) || !present(c.hi)) return where(k) + ": names a grain that is not there";
    }
    return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// State -> message

/// Writes n 8-byte words into `col` in `coding`; word i is `load(i)` (called in order).
template <class Load>
void put_words(schema::Column::Builder col, std::size_t n, schema::Coding coding, Load load) {
    col.setCoding(coding);
    std::uint8_t* out = col.initData(static_cast<capnp::uint>(8 * n)).begin();
    switch (coding) {
        case schema::Coding::PLAIN:
            for (std::size_t i = 0; i < n; ++i) shuffle::store64(out + 8 * i, load(i));
            return;
        case schema::Coding::SHUFFLE:
            shuffle::shuffle8(n, out, load);
            return;
        case schema::Coding::DELTA_SHUFFLE: {
            std::uint64_t prev = 0;
            shuffle::shuffle8(n, out, [&prev, &load](std::size_t i) {
                const std::uint64_t w = load(i);
                const std::uint64_t d = w - prev;
                prev = w;
                return d;
            });
            return;
        }
    }
    throw Error("snapshot: unknown column coding");
}

template <class T>
void put_column(schema::Column::Builder col, const std::vector<T>& v, schema::Coding coding) {
    static_assert(sizeof(T) == 8);
    put_words(col, v.size(), coding,
              [&v](std::size_t i) { return std::bit_cast<std::uint64_t>(v[i]); });
}

/// The ContactLaw fields of schema version 1, by the key of the parameter they hold.
struct LawField {
    const char* key;
    double (schema::ContactLaw::Reader::*get)() const;
    void (schema::ContactLaw::Builder::*set)(double);
};
constexpr LawField kLawFields[] = {
    {"kn", &schema::ContactLaw::Reader::getKn, &schema::ContactLaw::Builder::setKn},
    {"kt", &schema::ContactLaw::Reader::getKt, &schema::ContactLaw::Builder::setKt},
    {"gamma_n", &schema::ContactLaw::Reader::getGammaN, &schema::ContactLaw::Builder::setGammaN},
    {"gamma_t", &schema::ContactLaw::Reader::getGammaT, &schema::ContactLaw::Builder::setGammaT},
    {"mu", &schema::ContactLaw::Reader::getMu, &schema::ContactLaw::Builder::setMu},
};
const LawField* law_field(std::string_view key) {
    for (const LawField& f : kLawFields)
        if (key == f.key) return &f;
    return nullptr;
}

/// The law's schema id, then each parameter in the field of its key or else in `params`.
void put_law(schema::ContactLaw::Builder b, const ContactLawSpec& law) {
    b.setKind(static_cast<schema::LawKind>(law_schema_id(law)));
    std::vector<std::pair<const char*, double>> rest;
    for_each_param(law, [&](const ParamInfo& q, double v) {
        if (const LawField* f = law_field(q.key))
            (b.*(f->set))(v);
        else
            rest.emplace_back(q.key, v);
    });
    if (rest.empty()) return;  // a schema-v1 law: nothing but the v1 fields
    auto list = b.initParams(static_cast<unsigned>(rest.size()));
    for (unsigned k = 0; k < rest.size(); ++k) {
        list[k].setKey(rest[k].first);
        list[k].setValue(rest[k].second);
    }
}
schema::Kinematics to_schema(Kinematics k) {
    return k == Kinematics::Consistent ? schema::Kinematics::CONSISTENT
                                       : schema::Kinematics::LAMMPS;
}
schema::DriveMode to_schema(AxisDrive::Mode m) {
    switch (m) {
        case AxisDrive::Mode::Fixed:
            return schema::DriveMode::FIXED;
        case AxisDrive::Mode::Rate:
            return schema::DriveMode::RATE;
        case AxisDrive::Mode::Stress:
            return schema::DriveMode::STRESS;
        case AxisDrive::Mode::Oscillate:
            return schema::DriveMode::OSCILLATE;
    }
    throw Error("snapshot: unknown AxisDrive mode " + std::to_string(static_cast<int>(m)));
}
schema::StressComponent to_schema(StressComponent c) {
    switch (c) {
        case StressComponent::XX:
            return schema::StressComponent::XX;
        case StressComponent::YY:
            return schema::StressComponent::YY;
        case StressComponent::Pressure:
            return schema::StressComponent::PRESSURE;
        case StressComponent::Shear:
            return schema::StressComponent::SHEAR;
    }
    throw Error("snapshot: unknown stress component " + std::to_string(static_cast<int>(c)));
}

void put_box(schema::Box::Builder b, const Box& box) {
    b.setLx(box.lx);
    b.setLy(box.ly);
    b.setXy(box.xy);
}

void put_drive(schema::AxisDrive::Builder b, const AxisDrive& d) {
    b.setMode(to_schema(d.mode));
    b.setRate(d.rate);
    b.setTarget(d.target);
    b.setComponent(to_schema(d.component));
    b.setTP(d.t_p);
    b.setBRef(d.b_ref);
    b.setAmplitude(d.amplitude);
    b.setPeriod(d.period);
    b.setT0(d.t0);
    b.setRef(d.ref);
}

void put_state(schema::State::Builder b, const State& s, const EncodeOptions& o) {
    using schema::Coding;
    const Coding ids = o.shuffle ? Coding::DELTA_SHUFFLE : Coding::PLAIN;
    const Coding words = o.shuffle ? Coding::SHUFFLE : Coding::PLAIN;
    const Particles& p = s.particles;
    auto pb = b.initParticles();
    pb.setCount(p.size());
    put_column(pb.initId(), p.id, ids);
    put_column(pb.initRadius(), p.radius, words);
    put_column(pb.initMass(), p.mass, words);
    put_column(pb.initInertia(), p.inertia, words);
    put_column(pb.initX(), p.x, words);
    put_column(pb.initY(), p.y, words);
    put_column(pb.initVx(), p.vx, words);
    put_column(pb.initVy(), p.vy, words);
    put_column(pb.initOmega(), p.omega, words);
    put_column(pb.initFx(), p.fx, words);
    put_column(pb.initFy(), p.fy, words);
    put_column(pb.initTorque(), p.torque, words);
    if (p.tracks_theta()) put_column(pb.initTheta(), p.theta, words);

    put_box(b.initBox(), s.box);
    put_box(b.initBoxRate(), s.box_rate);

    const std::vector<ContactRecord>& c = s.contacts;
    auto cb = b.initContacts();
    cb.setCount(c.size());
    put_words(cb.initLo(), c.size(), ids, [&c](std::size_t i) { return c[i].lo; });
    put_words(cb.initHiMinusLo(), c.size(), words,
              [&c](std::size_t i) { return c[i].hi - c[i].lo; });
    put_words(cb.initSx(), c.size(), words,
              [&c](std::size_t i) { return std::bit_cast<std::uint64_t>(c[i].sx); });
    put_words(cb.initSy(), c.size(), words,
              [&c](std::size_t i) { return std::bit_cast<std::uint64_t>(c[i].sy); });

    b.setStep(s.step);
    b.setTime(s.time);
    b.setStrain(s.strain);
    b.setForcesValid(s.forces_valid);
    b.setSeed(s.seed);

    auto db = b.initDynamics();
    const Dynamics& d = s.dynamics;
    put_law(db.initLaw(), d.law);
    db.setDt(d.dt);
    db.setKinematics(to_schema(d.kinematics));
    auto defb = db.initDeformation();
    put_drive(defb.initX(), d.deformation.x);
    put_drive(defb.initY(), d.deformation.y);
    put_drive(defb.initXy(), d.deformation.xy);
    db.setMaxOverlapFraction(d.max_overlap_fraction);

    auto qb = b.initProtocol();
    const ProtocolState& q = s.protocol;
    qb.setStage(q.stage);
    qb.setStageIndex(q.stage_index);
    qb.setStageStartStep(q.stage_start_step);
    qb.setStageStartTime(q.stage_start_time);
    qb.setStageStartStrain(q.stage_start_strain);
    qb.setNextEvent(q.next_event);
    qb.setAux(q.aux);
}

void put_provenance(schema::Provenance::Builder b, const Provenance& p) {
    b.setVersion(p.version);
    b.setGitCommit(p.git_commit);
    b.setCompiler(p.compiler);
    b.setFlags(p.flags);
    b.setCreatedUtc(p.created_utc);
    b.setParentHash(p.parent_hash);
    b.setConfigHash(p.config_hash);
    b.setNote(p.note);
}

// ---------------------------------------------------------------------------------------------
// message -> State

std::string str(capnp::Text::Reader t) {
    return std::string(t.cStr(), t.size());
}

/// Thrown inside the decoder with the problem only; decode_snapshot prefixes the file name.
struct Bad {
    std::string what;
};

std::string enum_problem(const char* field, std::uint16_t raw);

/// A column's blob, checked to hold n words before anything of size n is allocated. (Each
/// getData() counts against the traversal limit, so it is read once.)
struct CheckedColumn {
    schema::Coding coding;
    capnp::Data::Reader data;
};
CheckedColumn check_column(schema::Column::Reader col, std::uint64_t n, const char* field) {
    const capnp::Data::Reader data = col.getData();
    if (data.size() / 8 != n || data.size() % 8 != 0)
        throw Bad{std::string(field) + " holds " + std::to_string(data.size()) +
                  " bytes, expected " + std::to_string(n) + " values of 8 bytes"};
    return {col.getCoding(), data};
}

/// Decodes the n words of a checked column, whatever its coding: `store(i, w)` in order.
template <class Store>
void get_words(const CheckedColumn& col, std::size_t n, const char* field, Store store) {
    const std::uint8_t* in = col.data.begin();
    switch (col.coding) {
        case schema::Coding::PLAIN:
            for (std::size_t i = 0; i < n; ++i) store(i, shuffle::load64(in + 8 * i));
            return;
        case schema::Coding::SHUFFLE:
            shuffle::unshuffle8(in, n, store);
            return;
        case schema::Coding::DELTA_SHUFFLE: {
            std::uint64_t acc = 0;
            shuffle::unshuffle8(in, n, [&acc, &store](std::size_t i, std::uint64_t w) {
                acc += w;
                store(i, acc);
            });
            return;
        }
    }
    throw Bad{enum_problem((std::string(field) + ".coding").c_str(),
                           static_cast<std::uint16_t>(col.coding))};
}

template <class T>
void get_column(schema::Column::Reader col, std::uint64_t n, const char* field,
                std::vector<T>& out) {
    static_assert(sizeof(T) == 8);
    const CheckedColumn checked = check_column(col, n, field);
    out.resize(static_cast<std::size_t>(n));
    get_words(checked, out.size(), field,
              [&out](std::size_t i, std::uint64_t w) { out[i] = std::bit_cast<T>(w); });
}

std::string enum_problem(const char* field, std::uint16_t raw) {
    return std::string(field) + " has unknown value " + std::to_string(raw) +
           " (written by a newer grainfork?)";
}

/// put_law's inverse. An unknown schema id is an error (never another law), and so is a
/// parameter in `params` that the law lacks, has twice or is missing from it.
ContactLawSpec get_law(schema::ContactLaw::Reader b) {
    const auto raw = static_cast<std::uint16_t>(b.getKind());
    ContactLawSpec law;
    if (!law_spec_for_schema_id(raw, law)) throw Bad{enum_problem("dynamics.law.kind", raw)};
    const auto list = b.getParams();
    std::vector<bool> used(list.size(), false);
    for_each_param(law, [&](const ParamInfo& q, double& v) {
        if (const LawField* f = law_field(q.key)) {
            v = (b.*(f->get))();
            return;
        }
        bool found = false;
        for (unsigned k = 0; k < list.size(); ++k)
            if (str(list[k].getKey()) == q.key) {
                if (found)
                    throw Bad{std::string("dynamics.law.params: '") + q.key + "' appears twice"};
                v = list[k].getValue();
                used[k] = found = true;
            }
        if (!found)
            throw Bad{std::string("dynamics.law.params: law \"") + law_name(law) + "\" needs '" +
                      q.key + "', which is missing"};
    });
    for (unsigned k = 0; k < list.size(); ++k)
        if (!used[k])
            throw Bad{"dynamics.law.params: '" + str(list[k].getKey()) +
                      "' is not a parameter of law \"" + law_name(law) + "\""};
    return law;
}
Kinematics from_schema(schema::Kinematics k) {
    switch (k) {
        case schema::Kinematics::LAMMPS:
            return Kinematics::Lammps;
        case schema::Kinematics::CONSISTENT:
            return Kinematics::Consistent;
    }
    throw Bad{enum_problem("dynamics.kinematics", static_cast<std::uint16_t>(k))};
}
AxisDrive::Mode from_schema(schema::DriveMode m, const std::string& field) {
    switch (m) {
        case schema::DriveMode::FIXED:
            return AxisDrive::Mode::Fixed;
        case schema::DriveMode::RATE:
            return AxisDrive::Mode::Rate;
        case schema::DriveMode::STRESS:
            return AxisDrive::Mode::Stress;
        case schema::DriveMode::OSCILLATE:
            return AxisDrive::Mode::Oscillate;
    }
    throw Bad{enum_problem(field.c_str(), static_cast<std::uint16_t>(m))};
}
StressComponent from_schema(schema::StressComponent c, const std::string& field) {
    switch (c) {
        case schema::StressComponent::XX:
            return StressComponent::XX;
        case schema::StressComponent::YY:
            return StressComponent::YY;
        case schema::StressComponent::PRESSURE:
            return StressComponent::Pressure;
        case schema::StressComponent::SHEAR:
            return StressComponent::Shear;
    }
    throw Bad{enum_problem(field.c_str(), static_cast<std::uint16_t>(c))};
}

Box get_box(schema::Box::Reader b) {
    return Box{b.getLx(), b.getLy(), b.getXy()};
}

AxisDrive get_drive(schema::AxisDrive::Reader b, const std::string& field) {
    AxisDrive d;
    d.mode = from_schema(b.getMode(), field + ".mode");
    d.rate = b.getRate();
    d.target = b.getTarget();
    d.component = from_schema(b.getComponent(), field + ".component");
    d.t_p = b.getTP();
    d.b_ref = b.getBRef();
    d.amplitude = b.getAmplitude();
    d.period = b.getPeriod();
    d.t0 = b.getT0();
    d.ref = b.getRef();
    return d;
}

State get_state(schema::State::Reader b) {
    State s;
    auto pb = b.getParticles();
    const std::uint64_t n = pb.getCount();
    Particles& p = s.particles;
    get_column(pb.getId(), n, "particles.id", p.id);
    get_column(pb.getRadius(), n, "particles.radius", p.radius);
    get_column(pb.getMass(), n, "particles.mass", p.mass);
    get_column(pb.getInertia(), n, "particles.inertia", p.inertia);
    get_column(pb.getX(), n, "particles.x", p.x);
    get_column(pb.getY(), n, "particles.y", p.y);
    get_column(pb.getVx(), n, "particles.vx", p.vx);
    get_column(pb.getVy(), n, "particles.vy", p.vy);
    get_column(pb.getOmega(), n, "particles.omega", p.omega);
    get_column(pb.getFx(), n, "particles.fx", p.fx);
    get_column(pb.getFy(), n, "particles.fy", p.fy);
    get_column(pb.getTorque(), n, "particles.torque", p.torque);
    if (pb.hasTheta() && n > 0) get_column(pb.getTheta(), n, "particles.theta", p.theta);

    s.box = get_box(b.getBox());
    s.box_rate = get_box(b.getBoxRate());

    auto cb = b.getContacts();
    const std::uint64_t m = cb.getCount();
    const CheckedColumn lo = check_column(cb.getLo(), m, "contacts.lo");
    const CheckedColumn dhi = check_column(cb.getHiMinusLo(), m, "contacts.hiMinusLo");
    const CheckedColumn sx = check_column(cb.getSx(), m, "contacts.sx");
    const CheckedColumn sy = check_column(cb.getSy(), m, "contacts.sy");
    std::vector<ContactRecord>& c = s.contacts;
    c.resize(static_cast<std::size_t>(m));
    get_words(lo, c.size(), "contacts.lo", [&c](std::size_t i, std::uint64_t w) { c[i].lo = w; });
    get_words(dhi, c.size(), "contacts.hiMinusLo",
              [&c](std::size_t i, std::uint64_t w) { c[i].hi = c[i].lo + w; });
    get_words(sx, c.size(), "contacts.sx",
              [&c](std::size_t i, std::uint64_t w) { c[i].sx = std::bit_cast<double>(w); });
    get_words(sy, c.size(), "contacts.sy",
              [&c](std::size_t i, std::uint64_t w) { c[i].sy = std::bit_cast<double>(w); });

    s.step = b.getStep();
    s.time = b.getTime();
    s.strain = b.getStrain();
    s.forces_valid = b.getForcesValid();
    s.seed = b.getSeed();

    auto db = b.getDynamics();
    Dynamics& d = s.dynamics;
    d.law = get_law(db.getLaw());
    d.dt = db.getDt();
    d.kinematics = from_schema(db.getKinematics());
    auto defb = db.getDeformation();
    d.deformation.x = get_drive(defb.getX(), "dynamics.deformation.x");
    d.deformation.y = get_drive(defb.getY(), "dynamics.deformation.y");
    d.deformation.xy = get_drive(defb.getXy(), "dynamics.deformation.xy");
    d.max_overlap_fraction = db.getMaxOverlapFraction();

    auto qb = b.getProtocol();
    ProtocolState& q = s.protocol;
    q.stage = str(qb.getStage());
    q.stage_index = qb.getStageIndex();
    q.stage_start_step = qb.getStageStartStep();
    q.stage_start_time = qb.getStageStartTime();
    q.stage_start_strain = qb.getStageStartStrain();
    q.next_event = qb.getNextEvent();
    q.aux = qb.getAux();
    return s;
}

Provenance get_provenance(schema::Provenance::Reader b) {
    Provenance p;
    p.version = str(b.getVersion());
    p.git_commit = str(b.getGitCommit());
    p.compiler = str(b.getCompiler());
    p.flags = str(b.getFlags());
    p.created_utc = str(b.getCreatedUtc());
    p.parent_hash = str(b.getParentHash());
    p.config_hash = str(b.getConfigHash());
    p.note = str(b.getNote());
    return p;
}

/// Decompresses the frame after the header into whole words; throws Bad.
kj::Array<capnp::word> decompress(std::span<const std::uint8_t> frame,
                                  std::uint64_t message_bytes) {
    if (frame.empty()) throw Bad{"truncated snapshot (zstd frame missing)"};
    const std::size_t frame_size = ZSTD_findFrameCompressedSize(frame.data(), frame.size());
    if (ZSTD_isError(frame_size)) {
        if (ZSTD_getErrorCode(frame_size) == ZSTD_error_srcSize_wrong)
            throw Bad{"truncated snapshot (zstd frame incomplete)"};
        throw Bad{std::string("corrupted snapshot (zstd frame: ") + ZSTD_getErrorName(frame_size) +
                  ")"};
    }
    if (frame_size < frame.size())
        throw Bad{std::to_string(frame.size() - frame_size) +
                  " unexpected bytes after the zstd frame (file corrupted or concatenated)"};
    const unsigned long long content = ZSTD_getFrameContentSize(frame.data(), frame.size());
    if (content == ZSTD_CONTENTSIZE_ERROR || content == ZSTD_CONTENTSIZE_UNKNOWN)
        throw Bad{"corrupted snapshot (zstd frame header)"};
    if (content != message_bytes)
        throw Bad{"corrupted snapshot (zstd frame holds " + std::to_string(content) +
                  " bytes, header says " + std::to_string(message_bytes) + ")"};
    if (message_bytes / kMaxZstdRatio > frame.size())
        throw Bad{"corrupted snapshot (header claims " + std::to_string(message_bytes) +
                  " bytes, impossible from " + std::to_string(frame.size()) + " compressed bytes)"};
    auto words = kj::heapArray<capnp::word>(static_cast<std::size_t>(message_bytes / 8));
    const std::size_t got =
        ZSTD_decompressDCtx(dctx(), words.begin(), message_bytes, frame.data(), frame.size());
    if (ZSTD_isError(got)) {
        if (ZSTD_getErrorCode(got) == ZSTD_error_checksum_wrong)
            throw Bad{"checksum mismatch (file corrupted)"};
        throw Bad{std::string("corrupted snapshot (zstd: ") + ZSTD_getErrorName(got) + ")"};
    }
    if (got != message_bytes)
        throw Bad{"corrupted snapshot (decompressed " + std::to_string(got) + " bytes, expected " +
                  std::to_string(message_bytes) + ")"};
    return words;
}

Snapshot decode_or_bad(std::span<const std::uint8_t> bytes, const std::string& name) {
    if (bytes.empty()) throw Bad{"empty file, not a grainfork snapshot"};
    const std::size_t magic_seen = std::min(bytes.size(), kMagic.size());
    if (!std::equal(bytes.begin(), bytes.begin() + magic_seen, kMagic.begin()))
        throw Error(not_a_snapshot(name, bytes));
    if (bytes.size() < 16)
        throw Bad{"truncated snapshot (" + std::to_string(bytes.size()) +
                  " bytes, shorter than the header)"};
    const std::uint32_t version = get_u32(bytes.data() + 8);
    const std::uint32_t header_bytes = get_u32(bytes.data() + 12);
    if (header_bytes < kHeaderBytes || header_bytes > kMaxHeaderBytes || header_bytes % 4 != 0)
        throw Bad{"corrupted snapshot header (header size " + std::to_string(header_bytes) + ")"};
    if (bytes.size() < header_bytes)
        throw Bad{"truncated snapshot (" + std::to_string(bytes.size()) +
                  " bytes, shorter than the header)"};
    if (get_u32(bytes.data() + header_bytes - 4) != header_check(bytes.data(), header_bytes))
        throw Bad{"header checksum mismatch (file corrupted)"};
    if (version == 0) throw Bad{"corrupted snapshot header (schema version 0)"};
    if (version > kSchemaVersion)
        throw Bad{"snapshot schema version " + std::to_string(version) +
                  " is newer than this grainfork (supports <= " + std::to_string(kSchemaVersion) +
                  "); upgrade grainfork to read it"};
    const std::uint64_t message_bytes = get_u64(bytes.data() + 16);
    if (message_bytes == 0 || message_bytes % 8 != 0)
        throw Bad{"corrupted snapshot header (message size " + std::to_string(message_bytes) + ")"};

    const kj::Array<capnp::word> words = decompress(bytes.subspan(header_bytes), message_bytes);

    Snapshot out;
    std::string stored_hash;
    try {
        capnp::ReaderOptions options;
        // Each object is visited once, so the message size bounds the traversal; the default
        // limit (64 MiB) would refuse large states.
        options.traversalLimitInWords = words.size() + 1024;
        capnp::FlatArrayMessageReader reader(words.asPtr(), options);
        if (reader.getEnd() != words.end())
            throw Bad{"corrupted snapshot (message shorter than its frame)"};
        auto root = reader.getRoot<schema::Snapshot>();
        if (root.getSchemaVersion() != version)
            throw Bad{"corrupted snapshot (message says schema version " +
                      std::to_string(root.getSchemaVersion()) + ", header " +
                      std::to_string(version) + ")"};
        if (!root.hasState()) throw Bad{"corrupted snapshot (no state in the message)"};
        out.state = get_state(root.getState());
        out.provenance = get_provenance(root.getProvenance());
        stored_hash = str(root.getStateHash());
    } catch (const kj::Exception& e) {
        throw Bad{"malformed snapshot message (" + std::string(e.getDescription().cStr()) + ")"};
    }
    out.schema_version = version;
    if (auto problem = structure_problem(out.state))
        throw Bad{"inconsistent state in snapshot: " + *problem};
    const std::string hash = state_hash(out.state);
    if (hash != stored_hash)
        throw Bad{"state hash mismatch (stored " + stored_hash.substr(0, 64) + ", decoded " + hash +
                  "): the file was written or read incorrectly"};
    out.read_hash = hash;
    return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Provenance current_provenance() {
    Provenance p;
    p.version = build::kVersion;
    p.git_commit = build::kGitCommit;
    p.compiler = build::kCompiler;
    p.flags = std::string(build::kFlags) + " (" + build::kBuildType + ")";
    p.created_utc = utc_timestamp();
    return p;
}

std::vector<std::uint8_t> frame_snapshot_message(std::span<const std::uint8_t> message,
                                                 std::uint32_t schema_version, int zstd_level) {
    const std::span<const std::uint8_t> chunks[] = {message};
    return frame_chunks(chunks, message.size(), schema_version, zstd_level);
}

namespace {

std::unique_ptr<capnp::MallocMessageBuilder> build_message(const State& state,
                                                           const Provenance& provenance,
                                                           const EncodeOptions& options) {
    if (auto problem = structure_problem(state))
        throw Error("cannot save snapshot: inconsistent state: " + *problem);
    const std::size_t n = state.particles.size(), m = state.contacts.size();
    // Sized so the whole message is one segment: blobs, the contact columns, and slack for the
    // small structs and texts.
    const std::size_t words = 13 * n + 4 * m + 1024;
    auto builder = std::make_unique<capnp::MallocMessageBuilder>(static_cast<capnp::uint>(
        std::min<std::size_t>(words, std::numeric_limits<std::uint32_t>::max() / 8)));
    auto root = builder->initRoot<schema::Snapshot>();
    root.setSchemaVersion(schema_version_of(state));
    put_state(root.initState(), state, options);
    put_provenance(root.initProvenance(), provenance);
    root.setStateHash(state_hash(state));
    return builder;
}

}  // namespace

std::uint32_t schema_version_of(const State& state) {
    return state.particles.tracks_theta() ? 2 : 1;
}

std::vector<std::uint8_t> encode_snapshot_message(const State& state,
                                                  const Provenance& provenance) {
    const auto builder = build_message(state, provenance, EncodeOptions{});
    const kj::Array<capnp::word> flat = capnp::messageToFlatArray(*builder);
    const auto bytes = flat.asBytes();
    return std::vector<std::uint8_t>(bytes.begin(), bytes.end());
}

std::vector<std::uint8_t> encode_snapshot(const State& state, const Provenance& provenance,
                                          const EncodeOptions& options) {
    const auto builder = build_message(state, provenance, options);
    // The flat-array layout of capnp::messageToFlatArray, streamed into zstd without a copy:
    // segment count - 1, each segment's size in words, padding to a word, then the segments.
    const auto segments = builder->getSegmentsForOutput();
    std::vector<std::uint32_t> table(segments.size() + 1 + (segments.size() + 1) % 2, 0);
    table[0] = static_cast<std::uint32_t>(segments.size() - 1);
    std::size_t total = table.size() * 4;
    for (std::size_t i = 0; i < segments.size(); ++i) {
        table[i + 1] = static_cast<std::uint32_t>(segments[i].size());
        total += segments[i].size() * sizeof(capnp::word);
    }
    std::vector<std::span<const std::uint8_t>> chunks;
    chunks.emplace_back(reinterpret_cast<const std::uint8_t*>(table.data()), table.size() * 4);
    for (const auto& seg : segments)
        chunks.emplace_back(reinterpret_cast<const std::uint8_t*>(seg.begin()),
                            seg.size() * sizeof(capnp::word));
    return frame_chunks(chunks, total, schema_version_of(state), options.zstd_level);
}

Snapshot decode_snapshot(std::span<const std::uint8_t> bytes, const std::string& name_for_errors) {
    try {
        return decode_or_bad(bytes, name_for_errors);
    } catch (const Bad& b) {
        throw Error(name_for_errors + ": " + b.what);
    }
}

void save_snapshot(const std::filesystem::path& path, const State& state,
                   const Provenance& provenance) {
    write_file_atomic(path, encode_snapshot(state, provenance));
}

Snapshot load_snapshot(const std::filesystem::path& path) {
    const std::vector<std::uint8_t> bytes = read_file_bytes(path);
    return decode_snapshot(bytes, path.string());
}

bool has_snapshot_magic(std::span<const std::uint8_t> bytes) {
    return bytes.size() >= kMagic.size() && std::equal(kMagic.begin(), kMagic.end(), bytes.begin());
}

}  // namespace grainfork
