# The motion-data part of library `model`: readers, writers, kinematics, features, dataset,
# the filmstrip renderer.
# Torch-free, so the fuzz preset can build it alone with clang.
file(GLOB MODEL_DATA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(model_data OBJECT ${MODEL_DATA_SOURCES})
target_include_directories(model_data PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(model_data PRIVATE ${MOTION_WARNINGS})
target_link_libraries(model_data PUBLIC nlohmann_json::nlohmann_json PNG::PNG)
set_target_properties(model_data PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(MOTION_FUZZ)
  # Coverage instrumentation and sanitizers for the libFuzzer targets in tests/fuzz.
  target_compile_options(model_data PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
endif()
