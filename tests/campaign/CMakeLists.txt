# tests of campaign/: the campaign file, its expansion into runs and tasks, the Slurm helpers
# (grainfork_add_test), and the end-to-end campaign scripts through the grainfork binary: on the
# local pool, and on a real single-node Slurm started by scripts/slurm-local.sh (skipped, with a
# message, when Slurm is not installed or we are not root).
grainfork_add_test(NAME test_campaign SOURCES CampaignTest.cpp DriverTest.cpp LIBS grainfork_campaign LABELS campaign)

# campaign.local leaves its campaign in build/campaign-tests/local; campaign.slurm compares its
# Slurm campaign's digest with that one (the fixture makes ctest run campaign.local first).
if(GRAINFORK_CLI)  # whole campaigns through the grainfork executable
  set(_local_out ${CMAKE_BINARY_DIR}/campaign-tests/local)
  add_test(NAME campaign.local COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/campaign_local.sh $<TARGET_FILE:grainfork> ${_local_out})
  set_tests_properties(campaign.local PROPERTIES LABELS "campaign;slow" TIMEOUT 1200 PROCESSORS 2
                       FIXTURES_SETUP campaign_local_out)
  add_test(NAME campaign.slurm COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/campaign_slurm.sh $<TARGET_FILE:grainfork> ${_local_out})
  set_tests_properties(campaign.slurm PROPERTIES LABELS "campaign;slurm;slow" TIMEOUT 1800 PROCESSORS 2
                       SKIP_RETURN_CODE 77 FIXTURES_REQUIRED campaign_local_out)
endif()
