# GoogleTest suites, one executable per library, plus benchmarks.
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
include(GoogleTest)

# Tests read the real data from ../shared/data beside the checkout, or from $MOTION_DATA_DIR at
# configure time (deploy/fetch-data.sh fills one), or -DMOTION_DATA_DIR.
if(DEFINED ENV{MOTION_DATA_DIR})
  set(default_data_dir $ENV{MOTION_DATA_DIR})
else()
  set(default_data_dir ${PROJECT_SOURCE_DIR}/../shared/data)
endif()
set(MOTION_DATA_DIR ${default_data_dir} CACHE PATH "CMU motion capture root")

# motion_test(NAME SOURCES... LIBS libs...)
function(motion_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_compile_options(${name} PRIVATE ${MOTION_WARNINGS})
  target_compile_definitions(${name} PRIVATE
    MOTION_DATA_DIR="${MOTION_DATA_DIR}" MOTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MOTION_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
endfunction()

file(GLOB TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${TEST_DIRS})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt AND NOT dir MATCHES "/fuzz$")
    add_subdirectory(${dir})
  endif()
endforeach()
