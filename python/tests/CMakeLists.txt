# pytest (Debian's python3-pytest) through ctest: one ctest test per file, each a bullet of
# issue 14's Tests section. The fixture python.run makes a small run directory (64 grains,
# sheared to γ = 0.01) with the CLI once; the tests read it through GRAINFORK_TEST_RUN.
set(_gf_run ${CMAKE_BINARY_DIR}/python/test-run)
add_test(NAME python.run
         COMMAND ${CMAKE_COMMAND} -E env OMP_NUM_THREADS=1
                 ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/make_run.py
                 $<TARGET_FILE:grainfork> ${_gf_run})
set_tests_properties(python.run PROPERTIES FIXTURES_SETUP python_run LABELS python TIMEOUT 600)
foreach(_t roundtrip info replay branch errors lifetime rundir micro events)
  add_test(NAME python.${_t}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${_t}.py)
  set_tests_properties(python.${_t} PROPERTIES
    FIXTURES_REQUIRED python_run LABELS python TIMEOUT 900
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;GRAINFORK_TEST_RUN=${_gf_run};GRAINFORK_BIN=$<TARGET_FILE:grainfork>;OMP_NUM_THREADS=1")
endforeach()
# The worked example runs on the fixture run (a short relaxation) and writes its two figures.
add_test(NAME python.example
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/examples/python/quickstart_analysis.py
                 ${_gf_run} --out ${CMAKE_CURRENT_BINARY_DIR}/example --relaxation-time 5)
set_tests_properties(python.example PROPERTIES
  FIXTURES_REQUIRED python_run LABELS python TIMEOUT 300
  PASS_REGULAR_EXPRESSION "wrote [^\n]*force_chains.png.*wrote [^\n]*relaxation.png"
  ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;OMP_NUM_THREADS=1")
