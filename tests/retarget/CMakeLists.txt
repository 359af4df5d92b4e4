motion_test(retarget_test
  SOURCES retarget_test.cpp rig_errors_test.cpp
  LIBS model)
