# File formats that are not snapshots: LAMMPS data, extended XYZ, thermo CSV, atomic text writes.
add_library(grainfork_io LammpsData.cpp MicroExport.cpp TextFile.cpp ThermoCsv.cpp Sha256.cpp AtomicFile.cpp FileError.cpp FileLock.cpp UtcTime.cpp)
target_link_libraries(grainfork_io PUBLIC grainfork_engine OpenSSL::Crypto)
