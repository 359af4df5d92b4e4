motion_test(e2e_test SOURCES e2e_test.cpp LIBS model_data)
add_dependencies(e2e_test motion-server motionctl motion-bench)
