motion_test(eval_metrics_test SOURCES frechet_test.cpp diversity_test.cpp pose_windows_test.cpp
  kinematic_checks_test.cpp motion_metrics_test.cpp window_distance_test.cpp LIBS model ${TORCH_LIBRARIES})
motion_test(eval_feature_network_test SOURCES feature_network_test.cpp LIBS model ${TORCH_LIBRARIES})
motion_test(eval_evaluation_test SOURCES evaluation_test.cpp LIBS model ${TORCH_LIBRARIES})
motion_test(eval_report_test SOURCES report_test.cpp control_report_test.cpp LIBS model ${TORCH_LIBRARIES})
# The CLI test runs motion-eval.
add_dependencies(eval_report_test motion-eval)
