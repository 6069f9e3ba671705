# The tools tested as programs: exit codes, messages, outputs.
if(NOT TARGET gala_io OR NOT TARGET gala-check)
  return()
endif()
gala_add_test(tools_test SOURCES tools_test.cpp DEPS gala::shard gala::io gala::core)
add_dependencies(tools_test gala-check gala-inspect gala-make-example gala-convert)
target_compile_definitions(tools_test PRIVATE GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# gala-embodiment as a program; OpenCV only to read its PNGs back
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)
gala_add_test(embodiment_tool_test SOURCES embodiment_tool_test.cpp
  DEPS gala::embodiment gala::core opencv_core opencv_imgcodecs)
add_dependencies(embodiment_tool_test gala-embodiment)
target_include_directories(embodiment_tool_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(embodiment_tool_test PRIVATE
  GALA_TEST_MODELS_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/models")
# the real dex-urdf models (tests/fixtures/dex_urdf specs) through gala-embodiment,
# gala-convert joints and gala-check; skips without ../shared/models or GALA_TEST_MODELS
gala_add_test(real_models_test SOURCES real_models_test.cpp DEPS gala::shard gala::geometry gala::core)
add_dependencies(real_models_test gala-embodiment gala-convert gala-check)
target_compile_definitions(real_models_test PRIVATE
  GALA_TEST_MODELS_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/models")
# gala-render as a program; OpenCV only to read its PNGs and MP4s back
if(TARGET gala-render)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs videoio)
  gala_add_test(render_tool_test SOURCES render_tool_test.cpp DEPS gala::core opencv_core opencv_imgcodecs opencv_videoio)
  add_dependencies(render_tool_test gala-render gala-make-example)
  target_include_directories(render_tool_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
