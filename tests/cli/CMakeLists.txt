# End-to-end tests through the grainfork binary (shell scripts). One OpenMP thread unless the
# script asks for more with --threads (results do not depend on the count).
add_test(NAME cli.resume_replay COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/resume_replay.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.resume_replay PROPERTIES LABELS "cli;slow" TIMEOUT 1200 PROCESSORS 2
                     ENVIRONMENT "OMP_NUM_THREADS=1")
# Kill it anywhere: SIGKILL/SIGTERM/SIGINT at random instants, then the same `grainfork run`
# again finishes with the bits of an uninterrupted run; no child survives; a changed config is
# refused.
add_test(NAME cli.kill_anywhere COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_anywhere.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.kill_anywhere PROPERTIES LABELS "cli;slow" TIMEOUT 900 PROCESSORS 2
                     ENVIRONMENT "OMP_NUM_THREADS=1")
# A full disk (a small tmpfs; skipped where it cannot be mounted): exit 1 naming the file,
# nothing written is damaged, the same command finishes once there is room.
add_test(NAME cli.disk_full COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/disk_full.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.disk_full PROPERTIES LABELS "cli" TIMEOUT 600 SKIP_RETURN_CODE 77 PROCESSORS 2
                     ENVIRONMENT "OMP_NUM_THREADS=1")
add_test(NAME cli.law_flags COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/law_flags.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.law_flags PROPERTIES LABELS "cli" TIMEOUT 120 ENVIRONMENT "OMP_NUM_THREADS=1")
# grainfork export: VTU read back by meshio equals the CSV; XYZ and dump-local parsed back; bad
# input (a --ref of another run, unknown format or field) exits 2 naming it.
add_test(NAME cli.export COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.export PROPERTIES LABELS "cli" TIMEOUT 300 ENVIRONMENT "OMP_NUM_THREADS=1")
# Events (issue 15): rewound states = fresh replays, kill + resume gives the same catalog,
# `events`, `branch --at-event`, `replay --verify`, bad [events] keys.
add_test(NAME cli.events COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/events.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.events PROPERTIES LABELS "cli" TIMEOUT 600 PROCESSORS 2
                     ENVIRONMENT "OMP_NUM_THREADS=1")
