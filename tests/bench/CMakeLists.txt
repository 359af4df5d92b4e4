# Google Benchmark executables: one per bench_*.cpp, linked to `model` (and torch where needed).
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${MOTION_WARNINGS})
  target_compile_definitions(${name} PRIVATE MOTION_DATA_DIR="${MOTION_DATA_DIR}"
    MOTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE model benchmark::benchmark ${TORCH_LIBRARIES})
endforeach()
