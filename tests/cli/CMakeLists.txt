# End-to-end tests through the grainfork binary (shell scripts).
add_test(NAME cli.resume_replay COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/resume_replay.sh $<TARGET_FILE:grainfork>)
set_tests_properties(cli.resume_replay PROPERTIES LABELS "cli" TIMEOUT 600)
