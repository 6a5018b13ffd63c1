# Shared by the end-to-end test scripts (sourced): a small run with branches, the bits a
# finished run is compared on, and a stand-in for the figure script.

# N = 64, a short preparation, a shear to γ = 0.04 with 4 snapshots, 2 short branch kinds each
# (8 jobs): a few seconds on 2 cores. Printed as TOML; add [output] keys after it.
small_run_config() {
    cat <<'CFG'
[system]
n = 64
seed = 3
[preparation]
compaction_rate = 4e-3
relax_time = 50.0
check_every = 250
ke_per_grain = 1e-8
[shear]
dt = 5e-3
rate = 1e-4
gamma_max = 0.04
[snapshots]
strains = [0.0, 0.004, 0.02, 0.04]
[branches]
kinds = ["oscillatory-shear", "relaxation"]
cycles = 10
fit_cycles = 5
relaxation_time = 20.0
relaxation_samples = 20
jobs = 2
[output]
thermo_every = 200
CFG
}

# The bits of a finished run: shear status, final and snapshot state hashes, the SHA-256 of
# thermo.csv, analysis/moduli.csv and analysis/relaxation.csv, and how many figures it has.
run_bits() {
    /usr/bin/python3 - "$1" <<'PY'
import hashlib, json, pathlib, sys
d = pathlib.Path(sys.argv[1])
m = json.load(open(d / "manifest.json"))
print(m["shear_status"], m["final_hash"], *[s["state_hash"] for s in m["snapshots"]])
for f in ["thermo.csv", "analysis/moduli.csv", "analysis/relaxation.csv"]:
    print(f, hashlib.sha256((d / f).read_bytes()).hexdigest())
print("figures", len(list((d / "analysis" / "figures").glob("*.png"))))
PY
}

# Writes a figure script to $1 that takes a moment and draws one empty PNG into DIR/figures or,
# for a run directory, DIR/analysis/figures (GRAINFORK_PLOT_SCRIPT=$1): matplotlib's real
# figures cost more than a small run (the Quickstart and Plot tests draw them), and no test
# compares figures.
stand_in_plot() {
    cat > "$1" <<'PY'
import pathlib, sys, time
time.sleep(0.3)
d = pathlib.Path(sys.argv[1])
d = d / "analysis" / "figures" if (d / "manifest.json").exists() else d / "figures"
d.mkdir(parents=True, exist_ok=True)
(d / "stand-in.png").write_bytes(b"")
PY
}
