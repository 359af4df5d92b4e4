motion_test(eval_metrics_test SOURCES frechet_test.cpp diversity_test.cpp pose_windows_test.cpp
  kinematic_checks_test.cpp LIBS model ${TORCH_LIBRARIES})
motion_test(eval_feature_network_test SOURCES feature_network_test.cpp LIBS model ${TORCH_LIBRARIES})
motion_test(eval_evaluation_test SOURCES evaluation_test.cpp LIBS model ${TORCH_LIBRARIES})
