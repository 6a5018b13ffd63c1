# tests of engine/ (grainfork_add_test): physics checks against analytic or independent results,
# brute-force oracles for the fast paths, and bitwise determinism. Small N throughout so the whole
# suite stays well under a minute in a Release build on 2 cores.
grainfork_add_test(NAME grainfork_engine_tests
  SOURCES
    BinaryCollisionTest.cpp
    CoulombTest.cpp
    ContactLawTest.cpp
    PhasesTest.cpp
    ConservationTest.cpp
    PeriodicImageTest.cpp
    DriftTest.cpp
    VirialStressTest.cpp
    MicroTest.cpp
    NeighborListTest.cpp
    DeterminismTest.cpp
    TiltStressTest.cpp
    UnitsTest.cpp
    RotationAngleTest.cpp
    SingleThreadEnvironment.cpp
  LIBS grainfork_engine
  LABELS engine
  TWO_CORES "Determinism.*")
