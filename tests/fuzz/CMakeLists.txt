# libFuzzer targets, one per reader (BVH, ASF, AMC). Built only by the `fuzz` preset (clang-14),
# where the top CMakeLists adds just model/data and this folder. smoke.sh runs each briefly.
set(MOTION_DATA_DIR ${PROJECT_SOURCE_DIR}/../shared/data CACHE PATH "CMU motion capture root")
foreach(reader bvh asf amc)
  add_executable(fuzz_${reader} fuzz_${reader}.cpp $<TARGET_OBJECTS:model_data>)
  target_include_directories(fuzz_${reader} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(fuzz_${reader} PRIVATE ${MOTION_WARNINGS} -fsanitize=fuzzer,address,undefined)
  target_compile_definitions(fuzz_${reader} PRIVATE MOTION_DATA_DIR="${MOTION_DATA_DIR}")
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${reader} PRIVATE nlohmann_json::nlohmann_json PNG::PNG)
endforeach()
