#pragma once
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engine/protocol/Stages.hpp"
#include "kinds/KindRegistry.hpp"
#include "run/EventDetectors.hpp"

namespace grainfork {

/// One run described by one TOML file (docs/config.md lists every key). Every value is
/// validated (the message names the key, the value and the allowed range) and unknown keys are
/// rejected by name. Units: reduced (d̄ = 1, ρ = 1, E = 1; time τ; stress E·d̄).
struct RunConfig {
    struct System {
        std::uint64_t n = 1000;
        std::uint64_t seed = 1;
        double size_ratio = 1.4;
    } system;
    struct Material {
        /// `law = "<name>"` and that law's parameter keys (engine/ContactLaw.hpp); the paper's
        /// Hertz/history law and table by default.
        ContactLawSpec law;
        std::string kinematics = "lammps";
        double max_overlap_fraction = kDefaultMaxOverlapFraction;
    } material;
    struct Preparation {
        double dt = kPaperPreparationDt;
        double phi_initial = 0.23;
        double phi_compact = 0.8;
        double compaction_rate = 1e-3;
        double relax_time = 7e4;
        double pressure = kPaperPressure;
        double tolerance = 0.01;
        double ke_per_grain = 1e-9;
        std::uint64_t check_every = 1000;
        double min_time = 0.0;
        double max_time = 1e6;
        double t_p = 6.0;
        double b_ref = 1e-2;
    } preparation;
    struct Shear {
        double dt = kPaperDt;
        /// γ̇; resolved from inertial_number or paper_inertial_number if one was given
        double rate = 2.625e-5;
        double inertial_number = 0.0;  ///< as given (0: not given): γ̇ = I·sqrt(σ_yy/ρ)/d̄
        /// one of the paper's I labels, as given (0: not given): γ̇ = (label/1.917)·sqrt(σ_yy/ρ)/d̄
        /// (engine/Units.hpp, docs/analysis.md)
        double paper_inertial_number = 0.0;
        double sigma_yy = kPaperPressure;
        double gamma_max = kPaperGammaMax;
        double t_p = 1.0;  ///< short enough that dilatancy leaves < 1% offset in σ_yy
        double b_ref = 1e-2;
    } shear;
    std::vector<double> snapshot_strains = default_strains();

    /// The default snapshot grid (docs/config.md): MODEL.md §7.5's 0 and 18 values log-spaced
    /// from 1e-4 to 0.3, plus the strains the paper names: 7.5e-5 and 1.5e-3 (its oscillatory
    /// loop, stated in its text and its caption respectively) and 0.15 (its micro-mechanics
    /// state γ_2, the start of the stationary stage): 22 strains.
    static std::vector<double> default_strains();
    /// Tests forked from every snapshot (MODEL.md §7.6–7.7, docs/branches.md); paper values
    /// by default. The kinds and their parameters come from the kind registry
    /// (kinds/KindRegistry.hpp): every parameter of every kind is a key of [branches].
    struct Branches {
        /// Which kinds run per snapshot (default: every kind with by_default).
        std::vector<std::string> kinds = default_kinds();
        /// Every kind's parameters by [branches] key (default: their defaults).
        ParamValues params = default_kind_params();
        std::uint64_t jobs = 0;        ///< concurrent branch processes (0: the core count)
        std::uint64_t retries = 1;     ///< re-runs of a crashed or timed-out job
        double timeout_seconds = 0.0;  ///< wall-time limit per attempt (0: none)
        /// `[branches.at]`: a kind listed here runs only from the snapshots at these target
        /// strains (each one of snapshots.strains); kinds not listed run from every snapshot.
        std::map<std::string, std::vector<double>> at;
        /// Whether `kind` runs from the snapshot at `target_strain`.
        bool runs_at(const std::string& kind, double target_strain) const;
        /// `frames`: times from the branch start, in the paper's t_N, at which the branches of
        /// `frame_kinds` save their whole state (docs/branches.md "Frames"); [] for none. By
        /// default the paper's t_A, t_B, t_C (its relaxation maps), skipped by a branch that
        /// ends before them; any other list must be reached by some kind of frame_kinds.
        std::vector<double> frames = default_frames();
        std::vector<std::string> frame_kinds = {"relaxation"};
        static std::vector<double> default_frames() { return {1e2, 2e2, 4.2e3}; }
    } branches;
    /// `[micro]`: the micro-mechanical tables and figures (docs/micro.md).
    struct Micro {
        /// The snapshot (by target strain, one of snapshots.strains) whose relaxation frames
        /// are drawn; unset: the largest strain whose relaxation saved frames.
        std::optional<double> relaxation_strain;
        /// `grainfork run` draws the micro-mechanical figures too (as `plot --micro`).
        bool figures = false;
    } micro;
    struct Output {
        std::uint64_t thermo_every = 1000;
        std::uint64_t checkpoint_every =
            0;  ///< steps between resume checkpoints (0: only at snapshots)
        /// Wall-clock minutes between resume checkpoints of the preparation and the shear
        /// (0: none); a kill loses at most this much of their work. Never changes a result.
        double checkpoint_minutes = 10.0;
    } output;
    /// `[events]`: plastic-event detectors during the shear, the rewinds to just before the
    /// selected events, the keyframes those replay from (docs/config.md).
    struct Events {
        EventParams detect;                ///< every, drop_*, peak_fraction, ke_*, z_levels
        bool rewind_peak = false;          ///< rewind the transient's peak
        std::uint64_t rewind_largest = 0;  ///< rewind the n largest drops
        double rewind_above = 0.0;         ///< rewind every drop with Δτ above this (0: none)
        std::uint64_t rewind_before_steps = 1000;  ///< the rewound state: steps before the onset
        double rewind_before_strain = 0.0;     ///< > 0: strain before the onset instead of steps
        bool rewind_after = false;             ///< also a snapshot after the event's end
        std::uint64_t rewind_after_steps = 0;  ///< … this many steps after it
        std::uint64_t keyframe_every = 0;      ///< steps between kept rewind bases (0: none)
        std::vector<std::string> kinds;        ///< branch kinds run from every rewound state
        bool enabled() const { return detect.every > 0; }
        bool rewinds() const { return rewind_peak || rewind_largest > 0 || rewind_above > 0.0; }
    } events;

    /// Parses and validates; grainfork::Error names the file, key and problem.
    static RunConfig from_file(const std::filesystem::path& file);
    static RunConfig from_string(const std::string& text, const std::string& name);

    /// The resolved configuration (all defaults filled) as TOML; from_string(to_toml()) gives
    /// back the same configuration.
    std::string to_toml() const;

    /// A key whose resolved value differs between two configurations.
    struct Difference {
        std::string key;  ///< "shear.rate"
        std::string mine, theirs;
    };
    /// The keys whose resolved values (to_toml(), comments aside) differ, in file order.
    std::vector<Difference> differences(const RunConfig& other) const;

    /// This configuration with `settings` ("section.key=value", the value in TOML syntax, e.g.
    /// `branches.relaxation_time=5700` or `branches.relaxation_start_velocity="streaming"`)
    /// applied over it and everything validated again; `origin` names the settings in errors.
    RunConfig with_settings(const std::vector<std::string>& settings,
                            const std::string& origin) const;

    const ContactLawSpec& material_law() const { return material.law; }
    /// The paper's time unit t_N = 2π·sqrt(m̄/(d̄·K_N)) of the material's K_N, in τ
    /// (engine/Units.hpp).
    double t_N() const;
    /// The times, in τ from the branch start, at which a branch of `kind` saves frames:
    /// branches.frames × t_N() if `kind` is one of branches.frame_kinds, else none.
    std::vector<double> frame_times(const BranchKind& kind) const;
    /// The law used during preparation: the material with μ_g = 0 and K_T = 0 (MODEL.md §7.2).
    ContactLawSpec preparation_law() const;
    Kinematics kinematics() const;

    /// Preparation stages §7.2–7.4 and the shear stage §7.5.
    Protocol preparation_protocol() const;
    Protocol shear_protocol() const;
};

/// docs/config.md's table of the contact laws and their `[material]` keys, generated from the
/// law registry (a test checks that the file holds it; `grainfork laws --markdown` prints it).
std::string contact_laws_markdown();

}  // namespace grainfork
