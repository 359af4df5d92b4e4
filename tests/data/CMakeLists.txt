# Motion-data tests: readers, writer, kinematics, features, dataset, format checks, bad input, CLI.
# They link the torch-free data objects rather than `model`: with libtorch loaded every test
# process starts in ~2 s instead of 0.03 s, and ctest runs each test as its own process.
file(GLOB DATA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
motion_test(data_tests SOURCES ${DATA_TEST_SOURCES} LIBS model_data)
add_dependencies(data_tests motion-data)  # cli_test.cpp runs it
