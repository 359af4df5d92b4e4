# Library `server` (services, sessions, scheduler, registry, metrics) and thin main. No torch:
# models run on the native engine (model_inference); jobs run motion-train / motion-eval as
# child processes.
find_package(tomlplusplus REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd)

# The /metrics endpoint on its own (no gRPC), so its tests build in seconds.
add_library(metrics_http STATIC metrics_http.cpp)
target_include_directories(metrics_http PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(metrics_http PRIVATE ${MOTION_WARNINGS})
target_link_libraries(metrics_http PUBLIC prometheus-cpp::core PRIVATE PkgConfig::MICROHTTPD)

file(GLOB SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/metrics_http.cpp)
add_library(server STATIC ${SERVER_SOURCES})
target_include_directories(server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(server PRIVATE ${MOTION_WARNINGS})
target_link_libraries(server PUBLIC model_inference motion_proto spdlog::spdlog
  prometheus-cpp::core metrics_http gRPC::grpc++_reflection
  PRIVATE CLI11::CLI11 tomlplusplus::tomlplusplus)

add_executable(motion-server main.cpp)
target_compile_options(motion-server PRIVATE ${MOTION_WARNINGS})
target_link_libraries(motion-server PRIVATE server CLI11::CLI11)
