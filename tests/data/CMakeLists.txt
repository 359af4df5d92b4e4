# Motion-data tests: readers, writer, kinematics, features, dataset, format checks, bad input.
file(GLOB DATA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
motion_test(data_tests SOURCES ${DATA_TEST_SOURCES} LIBS model)
