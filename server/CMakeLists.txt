# Library `server` (services, sessions, scheduler, registry, metrics) and thin main.
find_package(tomlplusplus REQUIRED)
file(GLOB SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(server STATIC ${SERVER_SOURCES})
target_include_directories(server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(server PRIVATE ${MOTION_WARNINGS})
target_link_libraries(server PUBLIC model motion_proto spdlog::spdlog
  prometheus-cpp::core gRPC::grpc++_reflection
  PRIVATE CLI11::CLI11 tomlplusplus::tomlplusplus)

add_executable(motion-server main.cpp)
target_compile_options(motion-server PRIVATE ${MOTION_WARNINGS})
target_link_libraries(motion-server PRIVATE server CLI11::CLI11)
