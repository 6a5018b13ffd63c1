# grainfork against LAMMPS gran/hertz/history on one packing (scripts/validate_lammps.py,
# docs/validation.md). Needs the `lmp` binary (Debian package lammps); without it the test is
# reported as skipped (exit 77), saying so.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME lammps.validate
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/validate_lammps.py
                   --grainfork $<TARGET_FILE:grainfork>)
  set_tests_properties(lammps.validate PROPERTIES LABELS "lammps" TIMEOUT 300
                       SKIP_RETURN_CODE 77 ENVIRONMENT "OMP_NUM_THREADS=1")
endif()
