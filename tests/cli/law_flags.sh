#!/usr/bin/env bash
# The md/import/replay law flags come from the law registry: for every law `grainfork laws`
# lists, `import --law NAME` with each of its parameter flags set stores exactly those values
# (read back with `info --json`); a flag of another law and a value out of range exit 2 naming
# the flag. Usage: law_flags.sh GRAINFORK_BINARY
set -euo pipefail
gf="$1"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
cat > two.data <<'DATA'
two grains

2 atoms
1 atom types
0 10 xlo xhi
0 10 ylo yhi
-0.5 0.5 zlo zhi

Atoms

1 1 1.0 1.0 3.0 5.0 0
2 1 1.0 1.0 6.0 5.0 0
DATA
"$gf" laws > laws.txt
/usr/bin/python3 - "$gf" <<'PY'
import json, subprocess, sys
gf = sys.argv[1]
laws, keys = [], {}
for line in open("laws.txt"):
    if not line.startswith(" "):
        laws.append(line.split(" ")[0]); keys[laws[-1]] = []
    else:
        keys[laws[-1]].append(line.split()[0])
assert "hertz" in laws and "hooke" in laws, laws
flag = lambda k: "--" + k.replace("_", "-")
for law in laws:
    args, want = [], {}
    for n, k in enumerate(keys[law]):
        want[k] = 0.25 + 0.125 * n            # distinct, inside every range
        args += [flag(k), repr(want[k])]
    subprocess.run([gf, "import", "two.data", "--out", "s.gfsnap", "--law", law] + args,
                   check=True, capture_output=True)
    got = json.loads(subprocess.run([gf, "info", "s.gfsnap", "--json"], check=True,
                                    capture_output=True, text=True).stdout)["dynamics"]["law"]
    assert got == dict(want, kind=law), (law, got, want)
    for other in laws:
        for k in keys[other]:
            if k in keys[law]:
                continue
            r = subprocess.run([gf, "import", "two.data", "--out", "x.gfsnap", "--law", law,
                                flag(k), "0.5"], capture_output=True, text=True)
            assert r.returncode == 2 and flag(k) + " is not a parameter of --law " + law in r.stderr, (law, k, r.stderr)
    for k in keys[law]:
        r = subprocess.run([gf, "import", "two.data", "--out", "x.gfsnap", "--law", law,
                            flag(k), "-1"], capture_output=True, text=True)
        assert r.returncode == 2 and flag(k) + " = -1: must be" in r.stderr, (law, k, r.stderr)
    print("ok", law, " ".join(keys[law]))
PY
