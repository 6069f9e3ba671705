# Documentation checks (Python, standard library only): docs/errors.md lists only messages
# that a test asserts and that the source prints.
add_test(NAME errors_doc COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/errors_doc_test.py --root ${PROJECT_SOURCE_DIR})
