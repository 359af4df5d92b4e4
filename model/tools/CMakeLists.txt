# Thin mains over library `model`.
foreach(tool motion-train motion-generate motion-eval)
  string(REPLACE "-" "_" src ${tool})
  add_executable(${tool} ${src}.cpp)
  target_compile_options(${tool} PRIVATE ${MOTION_WARNINGS})
  target_link_libraries(${tool} PRIVATE model CLI11::CLI11 spdlog::spdlog ${TORCH_LIBRARIES})
endforeach()

# motion-data is torch-free: linking just the data objects spares it libtorch's ~2 s load per run.
add_executable(motion-data motion_data.cpp $<TARGET_OBJECTS:model_data>)
target_compile_options(motion-data PRIVATE ${MOTION_WARNINGS})
target_include_directories(motion-data PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(motion-data PRIVATE nlohmann_json::nlohmann_json PNG::PNG CLI11::CLI11 spdlog::spdlog)
