# motion-server in four libraries, one per folder, each linking only the ones below it:
#
#   server (server.cpp: MotionServer, the composition)  <- main.cpp (motion-server)
#     -> server_transport  transport/   gRPC services and reactors, request validation, status codes
#     -> server_jobs       jobs/        training / evaluation jobs as child processes (protobuf records)
#     -> server_engine     engine/      registry, scheduler, session manager: no gRPC, no protobuf
#     -> server_operations operations/  config, Prometheus metrics, the /metrics endpoint
#
# No torch anywhere: models run on the native engine (model_inference); jobs run motion-train /
# motion-eval. tests/server/layering.cmake checks the includes that linking cannot catch (gRPC's
# headers are on the system include path).
find_package(tomlplusplus REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd)

# server_library(NAME FOLDER): a static library of FOLDER/*.cpp.
function(server_library name folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  list(FILTER sources EXCLUDE REGEX "/metrics_http\\.cpp$")
  add_library(${name} STATIC ${sources})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${MOTION_WARNINGS})
endfunction()

# The /metrics endpoint on its own, so its tests build in seconds.
add_library(metrics_http STATIC operations/metrics_http.cpp)
target_include_directories(metrics_http PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(metrics_http PRIVATE ${MOTION_WARNINGS})
target_link_libraries(metrics_http PUBLIC prometheus-cpp::core PRIVATE PkgConfig::MICROHTTPD)

server_library(server_operations operations)
target_link_libraries(server_operations PUBLIC prometheus-cpp::core metrics_http
  PRIVATE CLI11::CLI11 tomlplusplus::tomlplusplus)

server_library(server_engine engine)
target_link_libraries(server_engine PUBLIC model_inference server_operations PRIVATE spdlog::spdlog)

server_library(server_jobs jobs)
target_link_libraries(server_jobs PUBLIC server_engine motion_proto
  PRIVATE spdlog::spdlog tomlplusplus::tomlplusplus)

server_library(server_transport transport)
target_link_libraries(server_transport PUBLIC server_engine server_jobs motion_proto
  PRIVATE spdlog::spdlog)

add_library(server STATIC server.cpp)
target_include_directories(server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(server PRIVATE ${MOTION_WARNINGS})
target_link_libraries(server PUBLIC server_transport gRPC::grpc++_reflection PRIVATE spdlog::spdlog)

add_executable(motion-server main.cpp)
target_compile_options(motion-server PRIVATE ${MOTION_WARNINGS})
target_link_libraries(motion-server PRIVATE server CLI11::CLI11 spdlog::spdlog)
