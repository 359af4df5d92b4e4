motion_test(model_test
  SOURCES net_test.cpp losses_test.cpp training_test.cpp checkpoint_test.cpp shipped_model_test.cpp
          train_cli_test.cpp filters_test.cpp foot_lock_test.cpp
  LIBS model ${TORCH_LIBRARIES})
add_dependencies(model_test motion-generate motion-train)
