// The Python module grainfork._core (docs/python.md): a thin layer over the libraries the CLI
// calls. Every computation here is a library call the CLI shares; this file converts arguments
// and results (numpy arrays, dicts) and maps grainfork::Error to ValueError, grainfork::BlowUp
// to RuntimeError with the CLI's messages.
#include <omp.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "analysis/CsvTable.hpp"
#include "branches/BranchJobs.hpp"
#include "branches/BranchRunner.hpp"
#include "engine/Error.hpp"
#include "engine/Micro.hpp"
#include "engine/Simulation.hpp"
#include "engine/Units.hpp"
#include "grainfork/BuildInfo.hpp"
#include "io/AtomicFile.hpp"
#include "io/LammpsData.hpp"
#include "io/MicroExport.hpp"
#include "io/TextFile.hpp"
#include "kinds/KindRegistry.hpp"
#include "run/EventRewind.hpp"
#include "run/Replay.hpp"
#include "run/RunConfig.hpp"
#include "run/RunDirectory.hpp"
#include "snapshot/Snapshot.hpp"
#include "snapshot/SnapshotInfo.hpp"
#include "snapshot/StateHash.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace grainfork::python {

namespace {

/// A snapshot as Python sees it: immutable, so the arrays that view its vectors stay valid for
/// as long as they keep it alive (each view holds a reference to it).
struct PySnapshot {
    Snapshot snap;
    std::string file;  ///< absolute path it was loaded from ("" if made in memory)
    std::uintmax_t file_bytes = 0;
    mutable std::string hash;  ///< state hash, computed once
    const std::string& state_hash() const {
        if (hash.empty()) hash = grainfork::state_hash(snap.state);
        return hash;
    }
};

/// A read-only numpy view of `v`, kept alive by `owner` (zero copy).
template <class T>
py::array view(const std::vector<T>& v, py::handle owner) {
    py::array a(py::dtype::of<T>(), {static_cast<py::ssize_t>(v.size())}, {sizeof(T)}, v.data(),
                owner);
    py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
    return a;
}

/// An (N, 2) array of the columns a, b (a copy: the state stores them as separate vectors).
py::array_t<double> pairs(const std::vector<double>& a, const std::vector<double>& b) {
    py::array_t<double> out({static_cast<py::ssize_t>(a.size()), py::ssize_t{2}});
    auto m = out.mutable_unchecked<2>();
    for (std::size_t i = 0; i < a.size(); ++i) {
        m(static_cast<py::ssize_t>(i), 0) = a[i];
        m(static_cast<py::ssize_t>(i), 1) = b[i];
    }
    return out;
}

py::dict box_dict(const Box& b) {
    py::dict d;
    d["lx"] = b.lx;
    d["ly"] = b.ly;
    d["xy"] = b.xy;
    d["origin"] = py::make_tuple(0.0, 0.0);  // grainfork's cell has its origin at (0, 0)
    return d;
}

py::dict provenance_dict(const Provenance& p) {
    py::dict d;
    d["version"] = p.version;
    d["git_commit"] = p.git_commit;
    d["compiler"] = p.compiler;
    d["flags"] = p.flags;
    d["created_utc"] = p.created_utc;
    d["parent_hash"] = p.parent_hash;
    d["config_hash"] = p.config_hash;
    d["note"] = p.note;
    return d;
}

py::dict contacts_dict(const ContactHistory& h) {
    const auto n = static_cast<py::ssize_t>(h.size());
    py::array_t<std::uint64_t> lo(n), hi(n);
    py::array_t<double> spring({n, py::ssize_t{2}});
    auto l = lo.mutable_unchecked<1>();
    auto u = hi.mutable_unchecked<1>();
    auto s = spring.mutable_unchecked<2>();
    for (py::ssize_t k = 0; k < n; ++k) {
        const ContactRecord& c = h[static_cast<std::size_t>(k)];
        l(k) = c.lo;
        u(k) = c.hi;
        s(k, 0) = c.sx;
        s(k, 1) = c.sy;
    }
    py::dict d;
    d["i"] = lo;
    d["j"] = hi;
    d["spring"] = spring;
    return d;
}

/// A new 1-D array of `n` values get(k).
template <class T, class F>
py::array_t<T> array_of(std::size_t n, F get) {
    py::array_t<T> a(static_cast<py::ssize_t>(n));
    T* p = a.mutable_data();
    for (std::size_t k = 0; k < n; ++k) p[k] = get(k);
    return a;
}

/// An export column (io/MicroExport micro_columns) as an array: float64, int64 for a count,
/// bool for a flag.
py::array column_array(const MicroColumn& c) {
    const std::vector<double>& v = c.values;
    switch (c.type) {
        case ColumnType::Count:
            return array_of<std::int64_t>(
                v.size(), [&](std::size_t k) { return static_cast<std::int64_t>(v[k]); });
        case ColumnType::Flag:
            return array_of<bool>(v.size(), [&](std::size_t k) { return v[k] != 0.0; });
        case ColumnType::Real:
            break;
    }
    return py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
}

/// A snapshot in a message: its file, or "(memory)".
std::string label(const PySnapshot& s) {
    return s.file.empty() ? std::string("(memory)") : s.file;
}

/// What `grainfork export SNAP [--ref REF]` writes, as arrays: the same library calls
/// (micro_fields, micro_motion, micro_columns with every field), grains in storage order.
py::dict micro_dict(const PySnapshot& s, const PySnapshot* ref) {
    const State& state = s.snap.state;
    MicroFields fields;
    MicroMotion motion;
    MicroColumns columns;
    {
        py::gil_scoped_release nogil;
        fields = micro_fields(state);
        MicroFrame frame{&state, &fields};
        if (ref) {
            motion = micro_motion(ref->snap.state, state, "ref " + label(*ref), label(s));
            frame.nonaffine = &motion.u;
            frame.d2min = &motion.d2min;
        }
        columns = micro_columns(frame, select_fields({}, ref != nullptr, "fields"));
    }
    const std::vector<ContactField>& cs = fields.contacts;
    py::dict grains, contacts;
    grains["id"] = array_of<std::uint64_t>(state.particles.size(),
                                           [&](std::size_t q) { return state.particles.id[q]; });
    for (const MicroColumn& c : columns.grains) grains[py::str(c.name)] = column_array(c);
    contacts["i"] = array_of<std::uint64_t>(cs.size(), [&](std::size_t k) { return cs[k].i; });
    contacts["j"] = array_of<std::uint64_t>(cs.size(), [&](std::size_t k) { return cs[k].j; });
    contacts["a"] = array_of<std::int64_t>(cs.size(), [&](std::size_t k) { return cs[k].a; });
    contacts["b"] = array_of<std::int64_t>(cs.size(), [&](std::size_t k) { return cs[k].b; });
    for (const MicroColumn& c : columns.contacts) contacts[py::str(c.name)] = column_array(c);
    py::dict d;
    d["grains"] = grains;
    d["contacts"] = contacts;
    return d;
}

py::object json_loads(const std::string& text) {
    return py::module_::import("json").attr("loads")(text);
}

std::shared_ptr<PySnapshot> load(const fs::path& path) {
    auto s = std::make_shared<PySnapshot>();
    const std::vector<std::uint8_t> bytes = read_file_bytes(path);
    s->snap = decode_snapshot(bytes, path.string());
    s->file = fs::absolute(path).lexically_normal().string();
    s->file_bytes = bytes.size();
    return s;
}

/// The thread count for a run: `threads` if given, else the process default (OMP_NUM_THREADS
/// or all cores), as the CLI's --threads.
int g_default_threads = 1;

/// A simulation with the snapshot it started from (for the provenance of state()), advanced as
/// `grainfork replay` advances it (run/Replay.hpp ReplayDriver): by the run's shear protocol
/// for a prepared or shear-stage snapshot loaded from a run directory, else by its own dynamics.
class PySimulation {
  public:
    PySimulation(const PySnapshot& start, std::optional<int> threads)
        : threads_(threads.value_or(g_default_threads)),
          parent_hash_(start.state_hash()),
          config_hash_(start.snap.provenance.config_hash) {
        require(threads_ >= 1, "threads", threads_, ">= 1");
        std::optional<fs::path> dir;
        if (!start.file.empty()) dir = run_dir_of(start.file);
        py::gil_scoped_release nogil;
        omp_set_num_threads(threads_);
        driver_ = std::make_unique<ReplayDriver>(start.snap.state, dir ? &*dir : nullptr);
    }

    /// Advances to `target` with the GIL released; `callback(sim)` after every step that is a
    /// multiple of `every`. Without a callback the GIL is taken every 1000 steps to see Ctrl-C.
    void advance(const ReplayTarget& target, const std::function<void(PySimulation&)>& callback,
                 std::uint64_t every) {
        const std::uint64_t k = callback ? every : 1000;
        py::gil_scoped_release nogil;
        omp_set_num_threads(threads_);
        const auto t0 = std::chrono::steady_clock::now();
        try {
            driver_->advance(target, k, [&](Simulation&) {
                py::gil_scoped_acquire gil;
                if (PyErr_CheckSignals() != 0) throw py::error_already_set();
                if (callback) callback(*this);
            });
        } catch (...) {
            loop_seconds_ += seconds_since(t0);
            throw;
        }
        loop_seconds_ += seconds_since(t0);
    }

    void step(std::uint64_t n, const std::function<void(PySimulation&)>& callback,
              std::uint64_t every) {
        ReplayTarget t;
        t.step = sim().step_count() + n;
        advance(t, callback, every);
    }

    void run_to_strain(double g, const std::function<void(PySimulation&)>& callback,
                       std::uint64_t every) {
        ReplayTarget t;
        t.strain = g;
        advance(t, callback, every);
    }

    py::dict observe() {
        const Observables o = sim().observe();
        py::dict d;
        d["step"] = o.step;
        d["time"] = o.time;
        d["strain"] = o.strain;
        d["P"] = o.pressure;
        d["tau"] = o.tau;
        d["sxx"] = o.sxx;
        d["syy"] = o.syy;
        d["sxy"] = o.sxy;
        d["Z"] = o.z;
        d["phi"] = o.phi;
        d["ke"] = o.ke;
        d["Z_nr"] = o.z_nonrattler;
        d["contacts"] = o.contacts;
        d["sliding"] = o.sliding;
        d["lx"] = o.lx;
        d["ly"] = o.ly;
        d["xy"] = o.xy;
        d["I"] = units::inertial_number(sim().dynamics().deformation.shear_rate(), o.pressure);
        return d;
    }

    /// The current state as a Snapshot (provenance as `grainfork replay` writes it).
    std::shared_ptr<PySnapshot> state() {
        auto s = std::make_shared<PySnapshot>();
        s->snap.state = sim().state();
        s->snap.provenance = current_provenance();
        s->snap.provenance.parent_hash = parent_hash_;
        s->snap.provenance.config_hash = config_hash_;
        s->snap.provenance.note = "grainfork python Simulation.state()";
        return s;
    }

    void set_shear_rate(double rate) {
        Dynamics d = sim().dynamics();
        d.deformation.xy = AxisDrive::with_rate(rate);
        d.validate();
        sim().set_dynamics(d);
    }

    /// σ_yy held at `target` by stress control of L_y (None: L_y fixed). t_p, b_ref default to
    /// those of the current L_y controller.
    void set_sigma_yy(std::optional<double> target, std::optional<double> t_p,
                      std::optional<double> b_ref) {
        Dynamics d = sim().dynamics();
        if (!target) {
            d.deformation.y = AxisDrive::fixed();
        } else {
            const AxisDrive& y = d.deformation.y;
            const bool stress = y.mode == AxisDrive::Mode::Stress;
            if (!t_p && !stress) throw Error("t_p: required (L_y is not stress-controlled yet)");
            if (!b_ref && !stress)
                throw Error("b_ref: required (L_y is not stress-controlled yet)");
            require(*target > 0.0, "sigma_yy", *target, "> 0 (or None: L_y fixed)");
            d.deformation.y = AxisDrive::stress(*target, StressComponent::YY, t_p.value_or(y.t_p),
                                                b_ref.value_or(y.b_ref));
        }
        d.validate();
        sim().set_dynamics(d);
    }

    Simulation& sim() { return driver_->simulation(); }
    bool protocol_driven() const { return driver_->protocol_driven(); }
    double loop_seconds() const { return loop_seconds_; }
    int threads() const { return threads_; }

  private:
    static double seconds_since(std::chrono::steady_clock::time_point t0) {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    int threads_;
    std::string parent_hash_, config_hash_;
    std::unique_ptr<ReplayDriver> driver_;
    double loop_seconds_ = 0.0;
};

/// A Python value as a TOML literal for a `branches.KEY=VALUE` setting.
std::string toml_literal(const py::handle& v, const std::string& key) {
    if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
    if (py::isinstance<py::int_>(v)) return py::str(v).cast<std::string>();
    if (py::isinstance<py::float_>(v)) {
        const double x = v.cast<double>();
        if (std::isnan(x)) return "nan";
        if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
        return py::repr(v).cast<std::string>();  // shortest round trip, e.g. 5700.0, 1e-05
    }
    if (py::isinstance<py::str>(v))
        return py::module_::import("json").attr("dumps")(v).cast<std::string>();
    // a list for the [branches] keys that are lists (frames=[1e2, 2e2]); a kind's parameters
    // are single values
    const auto& params = kind_params();
    const bool param =
        std::any_of(params.begin(), params.end(), [&](const KindParam& p) { return p.key == key; });
    if (!param && (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v))) {
        std::string s = "[";
        for (const py::handle& x : v) s += (s.size() > 1 ? ", " : "") + toml_literal(x, key);
        return s + "]";
    }
    throw py::type_error(key + ": expected a bool, int, float, str or a list of them, got " +
                         py::str(v.get_type().attr("__name__")).cast<std::string>());
}

/// What `grainfork branch SNAP --kind K --out D [--set branches.KEY=VALUE ...]` runs, in this
/// process: the config of the snapshot's run directory (defaults outside one) with `params`.
struct PyBranch {
    std::string result_json;
    std::string timeseries;
    std::shared_ptr<PySnapshot> final_state;
    /// The frames the branch reached (result.json "frames", in its order); a branch process
    /// writes them as the "file" entries there, this one keeps them in memory.
    std::vector<std::shared_ptr<PySnapshot>> frames;
};

PyBranch run_branch_py(const PySnapshot& parent, const std::string& kind_name,
                       const py::kwargs& params) {
    std::vector<std::string> settings;
    for (const auto& [k, v] : params) {
        const std::string key = py::str(k).cast<std::string>();
        settings.push_back("branches." + key + "=" + toml_literal(v, key));
    }
    std::optional<fs::path> dir;
    if (!parent.file.empty()) dir = run_dir_of(parent.file);
    RunConfig config = dir ? RunConfig::from_file(*dir / layout::kConfig)
                           : RunConfig::from_string("", "(defaults)");
    config = with_branch_settings(config, settings, "branch()");
    const BranchKind& kind = find_kind(kind_name, "kind");
    const BranchSpec spec = make_spec(kind, config, parent.file, parent.state_hash());
    spec.validate();
    BranchOutput out;
    {
        py::gil_scoped_release nogil;
        out = run_branch(parent.snap.state, spec);
    }
    if (!out.ok)
        throw BlowUp("branch " + kind_name + " from " +
                     (parent.file.empty() ? std::string("(memory)") : parent.file) + ": " +
                     out.message);
    PyBranch b;
    b.result_json = out.result_json;
    b.timeseries = out.timeseries;
    b.final_state = std::make_shared<PySnapshot>();
    b.final_state->snap.state = std::move(out.final_state);
    b.final_state->snap.provenance = current_provenance();
    b.final_state->snap.provenance.parent_hash = parent.state_hash();
    b.final_state->snap.provenance.note = "grainfork python branch " + kind_name;
    for (BranchFrame& f : out.frames) {
        auto snap = std::make_shared<PySnapshot>();
        snap->snap.state = std::move(f.state);
        snap->snap.provenance = b.final_state->snap.provenance;
        b.frames.push_back(std::move(snap));
    }
    return b;
}

/// A CSV table (analysis::CsvTable) as a dict of columns: numbers as float arrays, anything
/// else as a list of str.
py::dict table_dict(const analysis::CsvTable& t) {
    py::dict d;
    for (const std::string& c : t.header()) {
        try {
            const std::vector<double> v = t.numbers(c);
            d[py::str(c)] = py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
        } catch (const Error&) {
            d[py::str(c)] = t.strings(c);
        }
    }
    return d;
}

py::dict snapshot_entry_dict(const SnapshotEntry& e) {
    py::dict d;
    d["index"] = e.index;
    d["target_strain"] = e.target_strain;
    d["strain"] = e.strain;
    d["step"] = e.step;
    d["time"] = e.time;
    d["file"] = e.file;
    d["state_hash"] = e.state_hash;
    d["bytes"] = e.bytes;
    if (e.thermo_rows) d["thermo_rows"] = *e.thermo_rows;
    if (!e.events_state.empty()) d["events_state"] = json_loads(e.events_state);
    return d;
}

py::dict event_snapshot_dict(const EventSnapshotEntry& e) {
    py::dict d;
    d["event"] = e.event;
    d["when"] = e.when;
    d["rule"] = e.rule;
    d["step"] = e.step;
    d["strain"] = e.strain;
    d["time"] = e.time;
    d["file"] = e.file;
    d["state_hash"] = e.state_hash;
    d["bytes"] = e.bytes;
    d["base"] = e.base;
    return d;
}

/// A run directory (docs/run-directory.md), read through the libraries the CLI uses.
struct PyRun {
    fs::path dir;
    explicit PyRun(const fs::path& d) : dir(fs::absolute(d).lexically_normal()) {
        Manifest::read(dir);  // "not a grainfork run directory" early
    }
    Manifest manifest() const { return Manifest::read(dir); }
};

}  // namespace

}  // namespace grainfork::python

PYBIND11_MODULE(_core, m) {
    using namespace grainfork;
    using namespace grainfork::python;
    m.doc() = "grainfork: sheared dry frictional granular media in 2D (docs/python.md)";
    m.attr("__version__") = build::kVersion;
    m.attr("git_commit") = build::kGitCommit;
    g_default_threads = omp_get_max_threads();

    // Translators are tried newest first: BlowUp (a grainfork::Error too) before Error.
    py::register_exception<Error>(m, "Error", PyExc_ValueError);
    py::register_exception<BlowUp>(m, "BlowUp", PyExc_RuntimeError);

    py::class_<PySnapshot, std::shared_ptr<PySnapshot>>(
        m, "Snapshot",
        "A snapshot file's state (read only). The 1-D arrays are zero-copy read-only views that "
        "keep the snapshot alive; the (N, 2) arrays and contacts are copies.")
        .def_static("load", &load, py::arg("path"), "Reads and checks a .gfsnap file.")
        .def(
            "save",
            [](const PySnapshot& s, const fs::path& path) {
                save_snapshot(path, s.snap.state, s.snap.provenance);
            },
            py::arg("path"), "Writes the snapshot (atomically), provenance as it is.")
        .def(
            "write_lammps_data",
            [](const PySnapshot& s, const fs::path& path) {
                write_lammps_data(path, s.snap.state);
            },
            py::arg("path"),
            "Writes the grains and box as a LAMMPS data file (as `md --write-data`: 17 digits).")
        .def_property_readonly("file", [](const PySnapshot& s) { return s.file; })
        .def_property_readonly("n",
                               [](const PySnapshot& s) { return s.snap.state.particles.size(); })
        .def_property_readonly("ids",
                               [](py::object self) {
                                   return view(self.cast<PySnapshot&>().snap.state.particles.id,
                                               self);
                               })
        .def_property_readonly("radii",
                               [](py::object self) {
                                   return view(self.cast<PySnapshot&>().snap.state.particles.radius,
                                               self);
                               })
        .def_property_readonly("masses",
                               [](py::object self) {
                                   return view(self.cast<PySnapshot&>().snap.state.particles.mass,
                                               self);
                               })
        .def_property_readonly("inertia",
                               [](py::object self) {
                                   return view(
                                       self.cast<PySnapshot&>().snap.state.particles.inertia, self);
                               })
        .def_property_readonly("spins",
                               [](py::object self) {
                                   return view(self.cast<PySnapshot&>().snap.state.particles.omega,
                                               self);
                               })
        .def_property_readonly(
            "angles",
            [](py::object self) -> py::object {
                const auto& theta = self.cast<PySnapshot&>().snap.state.particles.theta;
                if (theta.empty()) return py::none();  // not tracked (a version-1 snapshot)
                return view(theta, self);
            },
            "rotation angles θ [rad] (∫ω dt, counter-clockwise; storage order), or None for a "
            "snapshot written before grainfork tracked them")
        .def_property_readonly("torques",
                               [](py::object self) {
                                   return view(self.cast<PySnapshot&>().snap.state.particles.torque,
                                               self);
                               })
        .def_property_readonly("positions",
                               [](const PySnapshot& s) {
                                   return pairs(s.snap.state.particles.x, s.snap.state.particles.y);
                               })
        .def_property_readonly("velocities",
                               [](const PySnapshot& s) {
                                   return pairs(s.snap.state.particles.vx,
                                                s.snap.state.particles.vy);
                               })
        .def_property_readonly("forces",
                               [](const PySnapshot& s) {
                                   return pairs(s.snap.state.particles.fx,
                                                s.snap.state.particles.fy);
                               })
        .def_property_readonly(
            "contacts", [](const PySnapshot& s) { return contacts_dict(s.snap.state.contacts); })
        .def_property_readonly("box",
                               [](const PySnapshot& s) { return box_dict(s.snap.state.box); })
        .def_property_readonly("step", [](const PySnapshot& s) { return s.snap.state.step; })
        .def_property_readonly("time", [](const PySnapshot& s) { return s.snap.state.time; })
        .def_property_readonly("strain", [](const PySnapshot& s) { return s.snap.state.strain; })
        .def_property_readonly("state_hash", &PySnapshot::state_hash)
        .def_property_readonly("schema_version",
                               [](const PySnapshot& s) { return s.snap.schema_version; })
        .def_property_readonly(
            "provenance", [](const PySnapshot& s) { return provenance_dict(s.snap.provenance); })
        .def(
            "info",
            [](const PySnapshot& s) {
                return json_loads(snapshot_info_json(s.file, s.file_bytes, s.snap, s.state_hash()));
            },
            "The dict `grainfork info --json` prints.")
        .def(
            "micro", [](const PySnapshot& s, const PySnapshot* ref) { return micro_dict(s, ref); },
            py::arg("ref") = py::none(),
            "The micro-mechanical fields `grainfork export SNAP [--ref REF]` writes "
            "(docs/micro.md): {'grains': {...}, 'contacts': {...}} of arrays; with `ref` (a "
            "state of the same run) also ux, uy and d2min since it.")
        .def("__repr__", [](const PySnapshot& s) {
            return "<grainfork.Snapshot n=" + std::to_string(s.snap.state.particles.size()) +
                   " step=" + std::to_string(s.snap.state.step) +
                   " hash=" + s.state_hash().substr(0, 12) + ">";
        });

    py::class_<PySimulation>(m, "Simulation",
                             "The dynamics of a snapshot's state, as the CLI steps it.")
        .def(py::init<const PySnapshot&, std::optional<int>>(), py::arg("snapshot"),
             py::arg("threads") = py::none())
        .def("step", &PySimulation::step, py::arg("n") = 1, py::arg("callback") = nullptr,
             py::arg("every") = 0,
             "Advances n steps (GIL released); callback(sim) after every step that is a multiple "
             "of `every`.")
        .def("run_to_strain", &PySimulation::run_to_strain, py::arg("strain"),
             py::arg("callback") = nullptr, py::arg("every") = 0,
             "Steps to the first state with strain >= `strain` (as replay --to-strain).")
        .def("observe", &PySimulation::observe,
             "Observables of the last force evaluation (the thermo columns).")
        .def("state", &PySimulation::state, "The current state as a Snapshot.")
        .def("set_shear_rate", &PySimulation::set_shear_rate, py::arg("rate"),
             "Shear at a constant rate γ̇ (the tilt grows by γ̇·L_y·Δt per step).")
        .def("set_sigma_yy", &PySimulation::set_sigma_yy, py::arg("sigma_yy"),
             py::arg("t_p") = py::none(), py::arg("b_ref") = py::none(),
             "Hold σ_yy by stress control of L_y (None: L_y fixed).")
        .def_property_readonly("step_count", [](PySimulation& s) { return s.sim().step_count(); })
        .def_property_readonly("time", [](PySimulation& s) { return s.sim().time(); })
        .def_property_readonly("strain", [](PySimulation& s) { return s.sim().strain(); })
        .def_property_readonly("n", [](PySimulation& s) { return s.sim().size(); })
        .def_property_readonly("box", [](PySimulation& s) { return box_dict(s.sim().box()); })
        .def_property_readonly(
            "shear_rate",
            [](PySimulation& s) { return s.sim().dynamics().deformation.shear_rate(); })
        .def_property_readonly("dt", [](PySimulation& s) { return s.sim().dynamics().dt; })
        .def_property_readonly("threads", &PySimulation::threads)
        .def_property_readonly("protocol_driven", &PySimulation::protocol_driven,
                               "True if the run's shear protocol drives it (as replay).")
        .def_property_readonly("state_hash",
                               [](PySimulation& s) { return state_hash(s.sim().state()); })
        .def_property_readonly("neighbor_builds",
                               [](PySimulation& s) { return s.sim().neighbor_builds(); })
        .def_property_readonly("loop_seconds", &PySimulation::loop_seconds,
                               "Wall time inside step()'s stepping calls (as md's `loop`).");

    py::class_<PyBranch>(m, "BranchOutput", "What one branch produced (nothing written).")
        .def_property_readonly("result",
                               [](const PyBranch& b) { return json_loads(b.result_json); })
        .def_property_readonly(
            "timeseries",
            [](const PyBranch& b) {
                return table_dict(analysis::CsvTable::parse(b.timeseries, "timeseries.csv"));
            })
        .def_readonly("final_state", &PyBranch::final_state)
        .def_readonly("frames", &PyBranch::frames,
                      "The saved frames, as result['frames'] lists them (in memory).")
        .def_readonly("timeseries_csv", &PyBranch::timeseries);
    m.def("run_branch", &run_branch_py, py::arg("snapshot"), py::arg("kind"),
          "Runs one branch test in this process: result, timeseries and final state.");
    m.def(
        "branch",
        [](const PySnapshot& s, const std::string& kind, const py::kwargs& params) {
            return json_loads(run_branch_py(s, kind, params).result_json);
        },
        py::arg("snapshot"), py::arg("kind"),
        "The dict of the CLI's result.json for `grainfork branch SNAP --kind K "
        "[--set branches.KEY=VALUE]`.");

    py::class_<PyRun>(m, "Run", "A run directory (docs/run-directory.md).")
        .def(py::init<const fs::path&>(), py::arg("dir"))
        .def_property_readonly("dir", [](const PyRun& r) { return r.dir; })
        .def_property_readonly(
            "config",
            [](const PyRun& r) {
                const RunConfig c = RunConfig::from_file(r.dir / layout::kConfig);
                return py::module_::import("tomllib").attr("loads")(c.to_toml());
            },
            "The resolved config.toml as a dict.")
        .def_property_readonly(
            "manifest",
            [](const PyRun& r) { return json_loads(read_text(r.dir / layout::kManifest)); })
        .def_property_readonly(
            "thermo",
            [](const PyRun& r) {
                return table_dict(analysis::CsvTable::read(r.dir / layout::kThermo));
            },
            "thermo.csv as a dict of columns (numpy arrays; `stage` a list of str).")
        .def_property_readonly("snapshots",
                               [](const PyRun& r) {
                                   py::list l;
                                   for (const SnapshotEntry& e : r.manifest().snapshots)
                                       l.append(snapshot_entry_dict(e));
                                   return l;
                               })
        .def(
            "snapshot",
            [](const PyRun& r, std::size_t i) {
                const Manifest m = r.manifest();
                for (const SnapshotEntry& e : m.snapshots)
                    if (e.index == i) return load(r.dir / e.file);
                throw Error(r.dir.string() + ": manifest.json lists no snapshot " +
                            std::to_string(i));
            },
            py::arg("index"), "Loads snapshot `index` of the manifest.")
        .def("prepared", [](const PyRun& r) { return load(r.dir / layout::kPrepared); })
        .def(
            "branch_results",
            [](const PyRun& r) {
                py::dict d;
                const fs::path b = r.dir / layout::kBranches;
                if (!fs::is_directory(b)) return d;
                std::vector<fs::path> files;
                for (const auto& e : fs::recursive_directory_iterator(b))
                    if (e.path().filename() == job_files::kResult) files.push_back(e.path());
                std::sort(files.begin(), files.end());
                for (const fs::path& f : files)
                    d[py::make_tuple(f.parent_path().parent_path().filename().string(),
                                     f.parent_path().filename().string())] =
                        json_loads(read_text(f));
                return d;
            },
            "{(snapshot stem, kind): result.json} of every finished branch under branches/.")
        .def(
            "branch_timeseries",
            [](const PyRun& r, const std::string& stem, const std::string& kind) {
                return table_dict(analysis::CsvTable::read(r.dir / layout::kBranches / stem / kind /
                                                           job_files::kTimeseries));
            },
            py::arg("stem"), py::arg("kind"))
        .def(
            "table",
            [](const PyRun& r, const std::string& name) {
                return table_dict(
                    analysis::CsvTable::read(r.dir / layout::kAnalysis / (name + ".csv")));
            },
            py::arg("name"), "analysis/<name>.csv (moduli, relaxation, ...) as a dict of columns.")
        .def(
            "events",
            [](const PyRun& r) {
                const analysis::CsvTable t = analysis::CsvTable::parse(
                    read_events_csv(r.dir), (r.dir / layout::kEventsCsv).string());
                py::dict d = table_dict(t);
                d["kind"] = t.strings("kind");  // a list of str also when no event is catalogued
                return d;
            },
            "events.csv (what `grainfork events DIR --csv` prints) as a dict of columns.")
        .def(
            "event_snapshots",
            [](const PyRun& r) {
                py::list l;
                for (const EventSnapshotEntry& e : r.manifest().event_snapshots) {
                    py::dict d = event_snapshot_dict(e);
                    d["snapshot"] = load(r.dir / e.file);
                    l.append(d);
                }
                return l;
            },
            "The rewound states of manifest.json `event_snapshots`: each entry with its loaded "
            "Snapshot under 'snapshot'.")
        .def_property_readonly("summary", [](const PyRun& r) {
            return json_loads(read_text(r.dir / layout::kAnalysis / "summary.json"));
        });
}
