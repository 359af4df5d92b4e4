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

# CI smoke run of every benchmark: one iteration each (min_time 0), so they keep building and
# running; no timing is asserted. The 2-thread cases are left out: ctest runs two jobs on two cores.
foreach(src ${BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME bench_smoke.${name}
           COMMAND ${name} --benchmark_min_time=0 --benchmark_filter=-threads:2)
  set_tests_properties(bench_smoke.${name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 300)
endforeach()
