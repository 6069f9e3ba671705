# Crash and disk-fault trials (issue 9): SIGKILL during gala-convert and gala-train, then
# resume, must give the reference bytes and losses; a full disk must fail loudly and leave
# nothing that passes gala-check. Exit 77 (skipped) when tmpfs cannot be mounted (not root).
if(NOT TARGET gala-convert)
  return()
endif()
add_test(NAME crash_trials
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/crash_trials.py
                 --tools-dir $<TARGET_FILE_DIR:gala-convert> --trials 20)
set_tests_properties(crash_trials PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE LABELS crash)
