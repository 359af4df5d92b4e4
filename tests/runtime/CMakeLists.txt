# The native engine against the torch one, its weights file, and a step that allocates nothing.
motion_test(runtime_test
  SOURCES native_equality_test.cpp native_layers_test.cpp native_weights_test.cpp control_input_test.cpp
    latent_noise_test.cpp
  LIBS model ${TORCH_LIBRARIES})
add_dependencies(runtime_test motion-train)
# Its own executable: it replaces the global operator new to count allocations.
motion_test(runtime_alloc_test SOURCES native_alloc_test.cpp LIBS model ${TORCH_LIBRARIES})
