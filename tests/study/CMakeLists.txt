# scripts/study.py end to end on a tiny setting: every stage on the real tools, the
# report's tables, resumption (issue 12). Needs the trainer and Python's matplotlib.
if(NOT TARGET gala-train OR NOT TARGET gala-synth OR NOT TARGET gala-features)
  return()
endif()
add_test(NAME study_small
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_study.py
                 --tools-dir $<TARGET_FILE_DIR:gala-train>)
set_tests_properties(study_small PROPERTIES TIMEOUT 900 LABELS study)
