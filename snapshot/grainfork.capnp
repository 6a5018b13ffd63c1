# grainfork snapshot schema. Evolution rules (docs/snapshot-format.md §4), in short:
#  * fields and enumerants are only ever ADDED, with the next free ordinal; never renumbered,
#    retyped or removed (a field that is no longer used stays, marked "obsolete");
#  * a new field's default must mean what files that lack it meant;
#  * kSchemaVersion (snapshot/Snapshot.hpp) is bumped when an old reader could not load a new
#    file correctly by ignoring what it does not know (a new dynamics-relevant field, a changed
#    meaning or coding); readers refuse versions newer than their own.
#
# Per-grain and per-contact arrays are `Column`s, Data blobs in a named coding (byte-shuffled
# little-endian words, see Coding) rather than List(Float64): shuffled blobs compress much
# better under zstd at the same speed (bench/bench_snapshot.cpp has the figures).
@0xc1d7839dcf2af3b2;

using Cxx = import "/capnp/c++.capnp";
$Cxx.namespace("grainfork::schema");

struct Snapshot {
  schemaVersion @0 :UInt32;   # equals the version in the file header
  state @1 :State;
  provenance @2 :Provenance;
  stateHash @3 :Text;         # state_hash() of `state` at write time, re-checked on load
}

struct Provenance {
  version @0 :Text;           # grainfork version that wrote the file
  gitCommit @1 :Text;
  compiler @2 :Text;
  flags @3 :Text;
  createdUtc @4 :Text;        # ISO 8601, e.g. 2024-05-01T12:00:00Z
  parentHash @5 :Text;        # state hash of the snapshot this run started from ("" if none)
  configHash @6 :Text;        # hash of the run's config ("" if none)
  note @7 :Text;
}

# How a column of n 8-byte words (u64 integers, or the IEEE-754 bit patterns of Float64 values,
# so -0.0 and NaN payloads survive) is laid out in its blob. Every coding is lossless and
# applies to any column; the writer picks one per column.
enum Coding {
  plain @0;         # the n words, little-endian, in storage order (8n bytes)
  shuffle @1;       # the same bytes as 8 planes of n bytes, plane k holding byte k of every
                    # word (the Blosc "shuffle" filter): the exponent and high mantissa bytes of
                    # doubles of a similar scale then sit together, where zstd finds them
  deltaShuffle @2;  # word i replaced by w[i] - w[i-1] (mod 2^64, w[-1] = 0), then shuffled:
                    # for sorted or sequential integers such as ids
}

struct Column {
  coding @0 :Coding;
  data @1 :Data;    # 8 * count bytes
}

struct Particles {
  count @0 :UInt64;
  id @1 :Column;       # written deltaShuffle
  radius @2 :Column;   # Float64 columns written shuffle
  mass @3 :Column;
  inertia @4 :Column;
  x @5 :Column;
  y @6 :Column;
  vx @7 :Column;
  vy @8 :Column;
  omega @9 :Column;
  fx @10 :Column;
  fy @11 :Column;
  torque @12 :Column;
  theta @13 :Column;   # rotation angle, shuffle; absent: not tracked (written before it was)
}

struct Contacts {
  count @0 :UInt64;
  lo @1 :Column;         # min id, deltaShuffle (sorted, so the deltas are small)
  hiMinusLo @2 :Column;  # hi - lo (mod 2^64), shuffle
  sx @3 :Column;         # tangential spring (Float64), shuffle
  sy @4 :Column;
}

struct Box {
  lx @0 :Float64;
  ly @1 :Float64;
  xy @2 :Float64;
}

# A contact law's stable schema id (`schema_id` in engine/laws/*.hpp, registered in
# engine/ContactLaw.hpp). The enumerants name the laws of schema version 1; a law registered
# later is stored by its number alone, which a reader that does not know it refuses by name.
enum LawKind {
  hertz @0;
  hooke @1;
}

enum Kinematics {
  lammps @0;
  consistent @1;
}

enum DriveMode {
  fixed @0;
  rate @1;
  stress @2;
  oscillate @3;
}

enum StressComponent {
  xx @0;
  yy @1;
  pressure @2;
  shear @3;  # tau = -sigma_xy, for a stress-controlled tilt (added in schema version 1: an
             # older reader refuses it as an unknown enumerant, it never misreads it)
}

# A law's parameters: each one named like a field below (its config key) is stored there, every
# other one in `params` by its key. So hertz and hooke files are what schema version 1 wrote,
# and a new law needs no schema change.
struct ContactLaw {
  kind @0 :LawKind;
  kn @1 :Float64;
  kt @2 :Float64;
  gammaN @3 :Float64;       # key gamma_n
  gammaT @4 :Float64;       # key gamma_t
  mu @5 :Float64;
  params @6 :List(LawParam);
}

struct LawParam {
  key @0 :Text;             # the parameter's config key
  value @1 :Float64;
}

struct AxisDrive {
  mode @0 :DriveMode;
  rate @1 :Float64;
  target @2 :Float64;
  component @3 :StressComponent;
  tP @4 :Float64;
  bRef @5 :Float64;
  amplitude @6 :Float64;
  period @7 :Float64;
  t0 @8 :Float64;
  ref @9 :Float64;
}

struct Deformation {
  x @0 :AxisDrive;
  y @1 :AxisDrive;
  xy @2 :AxisDrive;
}

struct Dynamics {
  law @0 :ContactLaw;
  dt @1 :Float64;
  kinematics @2 :Kinematics;
  deformation @3 :Deformation;
  maxOverlapFraction @4 :Float64;
}

struct ProtocolState {
  stage @0 :Text;
  stageIndex @1 :UInt32;
  stageStartStep @2 :UInt64;
  stageStartTime @3 :Float64;
  stageStartStrain @4 :Float64;
  nextEvent @5 :UInt32;
  aux @6 :Float64;
}

struct State {
  particles @0 :Particles;
  box @1 :Box;
  boxRate @2 :Box;
  contacts @3 :Contacts;
  step @4 :UInt64;
  time @5 :Float64;
  strain @6 :Float64;
  forcesValid @7 :Bool;
  dynamics @8 :Dynamics;
  protocol @9 :ProtocolState;
  seed @10 :UInt64;
}
