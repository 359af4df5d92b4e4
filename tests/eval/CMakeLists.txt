motion_test(eval_metrics_test SOURCES frechet_test.cpp diversity_test.cpp pose_windows_test.cpp
  LIBS model ${TORCH_LIBRARIES})
