#include "snapshot/StateHash.hpp"

#include <bit>
#include <cstring>
#include <span>

#include "io/Sha256.hpp"

namespace grainfork {

namespace {

static_assert(std::endian::native == std::endian::little,
              "canonical encoding writes host words as little-endian");

// Compile-time guard: if a field is added to State or to any struct inside it, one of these
// bindings stops compiling, so the hash and the snapshot codec (snapshot/Snapshot.cpp) get
// extended before the new field can be silently dropped from snapshots.
[[maybe_unused]] void field_count_guard(const State& s) {
    [[maybe_unused]] const auto& [particles, box, box_rate, contacts, step, time, strain,
                                  forces_valid, dynamics, protocol, seed] = s;
    [[maybe_unused]] const auto& [id, radius, mass, inertia, x, y, vx, vy, omega, fx, fy, torque,
                                  theta] = s.particles;
    [[maybe_unused]] const auto& [lx, ly, xy] = s.box;
    [[maybe_unused]] const auto& [lo, hi, sx, sy] = ContactRecord{};
    [[maybe_unused]] const auto& [law, dt, kinematics, deformation, max_overlap] = s.dynamics;
    // The law's parameters are covered by its table (checked in engine/ContactLaw.hpp).
    [[maybe_unused]] const auto& [dx, dy, dxy] = s.dynamics.deformation;
    [[maybe_unused]] const auto& [mode, rate, target, component, t_p, b_ref, amplitude, period, t0,
                                  ref] = s.dynamics.deformation.x;
    [[maybe_unused]] const auto& [stage, stage_index, stage_start_step, stage_start_time,
                                  stage_start_strain, next_event, aux] = s.protocol;
}

/// Writes the canonical encoding into a sink with `void put(const void*, size_t)`.
template <class Sink>
class Canonical {
  public:
    explicit Canonical(Sink& sink) : sink_(sink) {}

    void u8(std::uint8_t v) { sink_.put(&v, 1); }
    void u32(std::uint32_t v) { sink_.put(&v, 4); }
    void u64(std::uint64_t v) { sink_.put(&v, 8); }
    void f64(double v) { sink_.put(&v, 8); }  // the bit pattern, copied, never converted
    void text(const std::string& s) {
        u64(s.size());
        sink_.put(s.data(), s.size());
    }
    template <class T>
    void column(const std::vector<T>& v) {
        static_assert(sizeof(T) == 8);
        u64(v.size());
        sink_.put(v.data(), v.size() * 8);
    }
    template <class E>
    void enumerator(E e) {
        u32(static_cast<std::uint32_t>(e));
    }

    void box(const Box& b) {
        f64(b.lx);
        f64(b.ly);
        f64(b.xy);
    }
    void drive(const AxisDrive& d) {
        enumerator(d.mode);
        f64(d.rate);
        f64(d.target);
        enumerator(d.component);
        f64(d.t_p);
        f64(d.b_ref);
        f64(d.amplitude);
        f64(d.period);
        f64(d.t0);
        f64(d.ref);
    }

    void state(const State& s) {
        static constexpr char kTag[] = "grainfork.state.v1";
        sink_.put(kTag, sizeof kTag);  // including the NUL
        const Particles& p = s.particles;
        column(p.id);
        for (const auto* c : {&p.radius, &p.mass, &p.inertia, &p.x, &p.y, &p.vx, &p.vy, &p.omega,
                              &p.fx, &p.fy, &p.torque})
            column(*c);
        box(s.box);
        box(s.box_rate);
        u64(s.contacts.size());
        for (const ContactRecord& c : s.contacts) {
            u64(c.lo);
            u64(c.hi);
            f64(c.sx);
            f64(c.sy);
        }
        u64(s.step);
        f64(s.time);
        f64(s.strain);
        u8(s.forces_valid ? 1 : 0);
        const Dynamics& d = s.dynamics;
        u32(law_schema_id(d.law));
        for_each_param(d.law, [this](const ParamInfo&, double v) { f64(v); });
        f64(d.dt);
        enumerator(d.kinematics);
        drive(d.deformation.x);
        drive(d.deformation.y);
        drive(d.deformation.xy);
        f64(d.max_overlap_fraction);
        const ProtocolState& q = s.protocol;
        text(q.stage);
        u32(q.stage_index);
        u64(q.stage_start_step);
        f64(q.stage_start_time);
        f64(q.stage_start_strain);
        u32(q.next_event);
        f64(q.aux);
        u64(s.seed);
        // last, and only when tracked: a state without it (from a snapshot of a version that
        // did not track it) keeps the hash that version gave it
        if (p.tracks_theta()) {
            text("theta");
            column(p.theta);
        }
    }

  private:
    Sink& sink_;
};

/// Buffers small writes so SHA-256 sees few, large updates; large columns go straight through.
class HashSink {
  public:
    void put(const void* p, std::size_t n) {
        if (n == 0) return;  // an empty vector's data() may be null, which memcpy must not see
        if (n >= sizeof buf_) {
            flush();
            sha_.update(p, n);
            return;
        }
        if (used_ + n > sizeof buf_) flush();
        std::memcpy(buf_ + used_, p, n);
        used_ += n;
    }
    std::string finish() {
        flush();
        return sha_.finish_hex();
    }

  private:
    void flush() {
        sha_.update(buf_, used_);
        used_ = 0;
    }
    Sha256 sha_;
    unsigned char buf_[4096];
    std::size_t used_ = 0;
};

class VectorSink {
  public:
    explicit VectorSink(std::vector<std::uint8_t>& out) : out_(out) {}
    void put(const void* p, std::size_t n) {
        if (n == 0) return;
        const auto* b = static_cast<const std::uint8_t*>(p);
        out_.insert(out_.end(), b, b + n);
    }

  private:
    std::vector<std::uint8_t>& out_;
};

}  // namespace

std::string state_hash(const State& s) {
    HashSink sink;
    Canonical<HashSink>(sink).state(s);
    return sink.finish();
}

std::vector<std::uint8_t> canonical_state_bytes(const State& s) {
    std::vector<std::uint8_t> out;
    out.reserve(256 + 8 * 12 * s.particles.size() + 32 * s.contacts.size());
    VectorSink sink(out);
    Canonical<VectorSink>(sink).state(s);
    return out;
}

bool bitwise_equal(const State& a, const State& b) {
    return canonical_state_bytes(a) == canonical_state_bytes(b);
}

}  // namespace grainfork
