motion_test(server_test
  SOURCES test_server.cpp stream_test.cpp group_test.cpp steering_test.cpp batching_test.cpp errors_test.cpp generate_test.cpp
          models_test.cpp health_test.cpp metrics_test.cpp shutdown_test.cpp config_test.cpp
          client_test.cpp licence_test.cpp control_test.cpp auth_test.cpp variety_test.cpp group_backpressure_test.cpp
  LIBS server client CLI11::CLI11)
add_dependencies(server_test motion-train)  # use_tiny_model() trains a second version
add_dependencies(server_test motionctl)  # licence_test.cpp runs it
motion_test(metrics_http_test SOURCES metrics_http_test.cpp LIBS metrics_http)
# Jobs: the server runs the real motion-train and motion-eval (and, for kill -9, motion-server).
motion_test(jobs_test SOURCES test_server.cpp jobs_test.cpp LIBS server client CLI11::CLI11)
add_dependencies(jobs_test motion-train motion-eval motion-server motionctl)
# The server's dependency direction (engine and operations without gRPC or protobuf).
add_test(NAME server.layering COMMAND ${CMAKE_COMMAND} -DSERVER_DIR=${PROJECT_SOURCE_DIR}/server
  -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
# One TCP send per connection and step (server/transport/tcp_cork.h), on real loopback sockets.
motion_test(tcp_cork_test SOURCES tcp_cork_test.cpp LIBS server_transport)
# Root motion, output axes and retargeting (OutputSpace) against world sessions of the same seed.
motion_test(root_motion_test SOURCES test_server.cpp root_motion_test.cpp output_space_calls_test.cpp
  retarget_call_test.cpp
  LIBS server client)
add_dependencies(root_motion_test motionctl)  # motionctl's flags are run too
# glTF 2.0 binary output, loaded back and through the Khronos validator (node tests/gltf/validate.js).
motion_test(gltf_test SOURCES test_server.cpp gltf_test.cpp ../gltf/glb_reader.cpp LIBS server client)
add_dependencies(gltf_test motionctl)
