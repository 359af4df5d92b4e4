# Thin mains over library `model`.
foreach(tool motion-data motion-train motion-generate motion-eval)
  string(REPLACE "-" "_" src ${tool})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src}.cpp)
    add_executable(${tool} ${src}.cpp)
    target_compile_options(${tool} PRIVATE ${MOTION_WARNINGS})
    target_link_libraries(${tool} PRIVATE model CLI11::CLI11 spdlog::spdlog ${TORCH_LIBRARIES})
  endif()
endforeach()
