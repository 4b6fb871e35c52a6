find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(fgmcal_core_tests
  core/cal_builder_test.cpp
  core/cal_file_test.cpp
  core/cal_math_test.cpp
  core/calibrator_test.cpp
  core/dac_correction_test.cpp
  core/fgm_header_test.cpp
  core/iso_time_test.cpp
  core/kernel_test.cpp
  core/spin_tone_test.cpp
  core/sim_chain_test.cpp
  core/contracts_test.cpp
  core/host_port_test.cpp
  support/alloc_counter.cpp)
target_link_libraries(fgmcal_core_tests PRIVATE fgmcal::core GTest::gtest_main fgmcal::options)
target_compile_definitions(fgmcal_core_tests PRIVATE FGMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(fgmcal_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)

add_executable(fgmcal_io_tests
  io/components_toml_test.cpp
  io/csv_samples_test.cpp
  io/recording_test.cpp)
target_link_libraries(fgmcal_io_tests PRIVATE fgmcal::io GTest::gtest_main fgmcal::options)
target_compile_definitions(fgmcal_io_tests PRIVATE FGMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(fgmcal_io_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS io)

# End-to-end: the real fgmcal binary against an independent Python
# implementation of CALIBRATION.md (Debian's python3-numpy).
add_test(NAME tool.fgmcal_cli COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_fgmcal_cli.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.fgmcal_cli PROPERTIES LABELS tool TIMEOUT 300)
# The spedas profile against an independent transcription of the mission's processing.
add_test(NAME tool.mission_profile COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_mission_profile.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.mission_profile PROPERTIES LABELS tool TIMEOUT 300)
# Spin-tone removal against an independent transcription of the mission's algorithm.
add_test(NAME tool.spin_tone COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_spin_tone.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.spin_tone PROPERTIES LABELS tool TIMEOUT 600)

if(FGMCAL_BUILD_DAEMON)
  add_executable(fgmcal_pipeline_tests
    pipeline/cal_registry_test.cpp
    pipeline/daemon_config_test.cpp
    pipeline/spsc_ring_test.cpp
    pipeline/spsc_ring_contract_test.cpp
    frames/raw_frame_decode_test.cpp)
  # The pipeline's own headers (the ring, the registry) are visible to its tests only.
  target_include_directories(fgmcal_pipeline_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/pipeline)
  target_link_libraries(fgmcal_pipeline_tests PRIVATE fgmcal::pipeline fgmcal::frames fgmcal::proto GTest::gtest_main
    fgmcal::options)
  target_compile_definitions(fgmcal_pipeline_tests PRIVATE FGMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(fgmcal_pipeline_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline)

  add_executable(fgmcal_pipeline_alloc_test pipeline/pipeline_alloc_test.cpp support/alloc_counter.cpp)
  target_link_libraries(fgmcal_pipeline_alloc_test PRIVATE fgmcal::pipeline fgmcal::proto GTest::gtest_main
    fgmcal::options)
  gtest_discover_tests(fgmcal_pipeline_alloc_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline)

  # End-to-end through the real daemon and tools (python3-zmq, python3-protobuf):
  # one CTest entry per unittest case, so they run in parallel and fail alone.
  function(fgmcal_add_py_tests script)
    foreach(t IN LISTS ARGN)
      add_test(NAME daemon.${t} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/daemon/${script} ${t})
      set_tests_properties(daemon.${t} PROPERTIES LABELS daemon TIMEOUT 300
        ENVIRONMENT "FGMCAL_BUILD=${PROJECT_BINARY_DIR}")
    endforeach()
  endfunction()
  add_test(NAME tool.exit_codes COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_exit_codes.py
    ${PROJECT_BINARY_DIR})
  set_tests_properties(tool.exit_codes PROPERTIES LABELS tool TIMEOUT 120)
  fgmcal_add_py_tests(test_mission.py
    MissionDaemonTest.test_live_replay_and_offline_are_identical_and_match_the_whole_series
    MissionDaemonTest.test_profile_switch_in_the_config_file
    MissionDaemonTest.test_rates_other_than_the_instruments_are_rejected)
  fgmcal_add_py_tests(test_promises.py
    PromisesTest.test_daemon_honours_kr_filter_model_and_averaging_mode
    PromisesTest.test_sigint_stops_the_daemon_cleanly
    PromisesTest.test_reject_log_is_one_line_per_reason_per_5_s
    PromisesTest.test_output_nodrop_false_never_waits_for_a_stalled_subscriber
    PromisesTest.test_frames_spanning_a_reload_use_one_cal_version_each
    PromisesTest.test_healthz_stays_ok_while_a_subscriber_back_pressures
    PromisesTest.test_per_axis_header_ranges_give_per_axis_kr)
  fgmcal_add_py_tests(test_tools.py
    ToolsTest.test_record_probe_and_count
    ToolsTest.test_record_duration_stops_on_time
    ToolsTest.test_replay_from_to_probe_and_loop
    ToolsTest.test_sub_csv_writes_every_sample_as_received)
  fgmcal_add_py_tests(test_monitoring.py
    Monitoring.test_rules_pass_promtool_and_every_alert_is_complete
    Monitoring.test_dashboard_panels_have_queries_and_ids
    Monitoring.test_every_metric_named_is_exported_by_the_daemon)
  fgmcal_add_py_tests(test_security.py
    Curve.test_revocation_with_a_malformed_line_still_revokes
    Curve.test_a_subscriber_key_cannot_publish
    Curve.test_revocation_cuts_open_connections_within_a_second
    Curve.test_handshakes_failing_before_zap_are_counted
    Curve.test_connect_input_recovers_after_a_refused_handshake
    Keygen.test_writes_a_pair_with_the_key_0600_and_refuses_to_overwrite_it
    Keygen.test_a_planted_link_is_neither_followed_nor_replaced_without_force
    Keygen.test_a_full_disk_is_a_failure_with_nothing_left_behind)
  fgmcal_add_py_tests(test_spin_tone.py
    SpinToneDaemonTest.test_live_estimate_is_frame_split_invariant_reproducible_and_tracks_the_offset
    SpinToneDaemonTest.test_exact_removal_of_a_recording_matches_the_reference
    SpinToneDaemonTest.test_profile_and_key_switch_it)
  fgmcal_add_py_tests(test_fgmcald.py
    DaemonTest.test_output_equals_offline_apply_bit_for_bit
    DaemonTest.test_topic_filtering_per_probe
    DaemonTest.test_hot_reload
    DaemonTest.test_bad_input_is_counted_and_good_frames_flow
    DaemonTest.test_block_loses_nothing_under_a_burst_far_larger_than_the_ring
    DaemonTest.test_sigterm_under_load_publishes_everything_received
    DaemonTest.test_drop_policies_count_exactly
    DaemonTest.test_sequence_gaps_are_counted
    DaemonTest.test_an_oversized_message_does_not_kill_a_connecting_input
    DaemonTest.test_sigterm_with_a_stalled_subscriber_and_an_endless_feed_is_bounded
    DaemonStartup)
  fgmcal_add_py_tests(test_faults.py
    FaultTest.test_input_publisher_restart_is_survived_and_the_gap_counted
    FaultTest.test_subscriber_restart
    FaultTest.test_cal_file_faults_while_frames_flow)
  fgmcal_add_py_tests(test_replay.py
    ReplayTest.test_live_replay_10x_max_and_offline_are_identical
    ReplayTest.test_torn_recording_reads_up_to_the_tear
    ReplayTest.test_dsl_of_a_constant_field_is_constant)
  fgmcal_add_py_tests(test_ops.py
    OpsTest.test_metrics_and_healthz_by_scraping
    OpsTest.test_curve_unknown_client_refused_known_served
    OpsTest.test_two_shards_behind_proxies_deliver_every_frame_once
    OpsTest.test_healthz_answers_within_100ms_under_idle_and_garbage_connections
    OpsTest.test_under_systemd_log_lines_carry_journald_priorities
    OpsTest.test_silent_input_is_reported_after_max_silence)
  # Bounded soak (60 s at 100x nominal): release only, since sanitizer quarantines grow RSS by design.
  add_test(NAME soak.Soak COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_faults.py Soak)
  set_tests_properties(soak.Soak PROPERTIES LABELS soak TIMEOUT 300
    ENVIRONMENT "FGMCAL_BUILD=${PROJECT_BINARY_DIR};FGMCAL_SOAK_SECONDS=60")
endif()

if(FGMCAL_BUILD_DAEMON)
  # fgm-archive: the archive, its HAPI server and the live page.
  add_executable(fgmcal_archive_tests archive/hapi_time_test.cpp)
  target_link_libraries(fgmcal_archive_tests PRIVATE fgmcal::archive GTest::gtest_main fgmcal::options)
  gtest_discover_tests(fgmcal_archive_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS archive)
  function(fgmcal_add_archive_tests script)
    foreach(t IN LISTS ARGN)
      add_test(NAME archive.${t} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/archive/${script} ${t})
      set_tests_properties(archive.${t} PROPERTIES LABELS archive TIMEOUT 300
        ENVIRONMENT "FGMCAL_BUILD=${PROJECT_BINARY_DIR}")
    endforeach()
  endfunction()
  fgmcal_add_archive_tests(test_hapi.py
    HapiTest.test_values_in_every_format_equal_the_published_frames
    HapiTest.test_metadata_endpoints_field_by_field
    HapiTest.test_error_codes_and_their_http_statuses
    HapiTest.test_time_forms_and_ranges_select_exactly
    HapiTest.test_the_readme_reader_reads_a_dataset
    HapiTest.test_sequence_gaps_are_stored_and_sigterm_commits)
  fgmcal_add_archive_tests(test_ingest.py
    IngestTest.test_daemon_frames_are_queryable_within_a_second_bit_for_bit
    IngestTest.test_import_twice_stores_once
    IngestTest.test_retention_keeps_the_newest_days
    IngestTest.test_kill_9_loses_at_most_the_open_batch_and_the_database_opens
    IngestTest.test_ingest_keeps_up_while_20_clients_stream_large_requests)
  fgmcal_add_archive_tests(test_quicklook_page.py
    QuicklookPageTest.test_page_draws_the_chosen_probe_and_advances)
endif()

if(FGMCAL_BUILD_DAEMON)
  # The Python client package, converter and quicklook against a running fgmcald.
  add_test(NAME clients.python COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/clients/test_client.py)
  set_tests_properties(clients.python PROPERTIES LABELS clients TIMEOUT 300
    ENVIRONMENT "FGMCAL_BUILD=${PROJECT_BINARY_DIR}")
endif()
