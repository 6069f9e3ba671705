# Tests of lib/io: every *_test.cpp here is part of io_test. Raw files are written by the
# tests themselves in the datasets' own layouts.
if(NOT TARGET gala-check)
  return()  # the converter tests run gala-check (gala::check left out)
endif()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
find_package(HDF5 REQUIRED COMPONENTS CXX)
file(GLOB GALA_IO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER GALA_IO_TESTS EXCLUDE REGEX "/lerobot[^/]*_test\\.cpp$")  # lerobot_test below, with Arrow
list(SORT GALA_IO_TESTS)
gala_add_test(io_test SOURCES ${GALA_IO_TESTS}
  DEPS gala::io gala::shard gala::embodiment gala::human HDF5::HDF5 opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_include_directories(io_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS})
# third-party robot models used as test data (never copied into the repository): the
# GALA_TEST_MODELS environment variable, else this default; tests skip where it is absent
target_compile_definitions(io_test PRIVATE GALA_TEST_MODELS_DEFAULT="${CMAKE_SOURCE_DIR}/../shared/models")
target_link_libraries(io_test PRIVATE ${PCL_LIBRARIES})
# tests of HDF5 faults that only an HDF5 with gala's patches survives (top-level CMakeLists.txt)
target_compile_definitions(io_test PRIVATE GALA_HDF5_PATCHED=$<BOOL:${GALA_HDF5_PATCHED}>)
# the MANO sequence exporters, run by Debian's python (numpy, h5py); their output is then
# converted by gala-convert mano
foreach(exporter hoi4d hamer)
  add_test(NAME io_${exporter}_to_mano_seq
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_${exporter}_to_mano_seq.py
            --script ${PROJECT_SOURCE_DIR}/scripts/${exporter}_to_mano_seq.py --tools-dir $<TARGET_FILE_DIR:gala-convert>)
  set_tests_properties(io_${exporter}_to_mano_seq PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endforeach()
# the converter tests run the tools as programs
add_dependencies(io_test gala-convert gala-check)
# LeRobot datasets: the tests write Parquet through Arrow C++ (the pyarrow wheel's) and MP4
# through OpenCV; built only where gala::io has the LeRobot reader
if(GALA_HAVE_LEROBOT)
  gala_add_test(lerobot_test SOURCES lerobot_test.cpp lerobot_tool_test.cpp
    DEPS gala::io gala::shard gala::embodiment GalaArrow::parquet opencv_core opencv_imgcodecs opencv_videoio)
  target_include_directories(lerobot_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  add_dependencies(lerobot_test gala-convert gala-check)
endif()
