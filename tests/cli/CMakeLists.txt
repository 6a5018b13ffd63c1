# End-to-end tests through the grainfork binary (shell scripts). One OpenMP thread unless the
# script asks for more with --threads (results do not depend on the count).
add_test(NAME cli.resume_replay COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/resume_replay.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.resume_replay PROPERTIES LABELS "cli;slow" TIMEOUT 1200
                     ENVIRONMENT "OMP_NUM_THREADS=1")
add_test(NAME cli.law_flags COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/law_flags.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.law_flags PROPERTIES LABELS "cli" TIMEOUT 120 ENVIRONMENT "OMP_NUM_THREADS=1")
