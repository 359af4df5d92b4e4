# Library `model`: motion data, the networks, training, generation, evaluation. No gRPC.
add_subdirectory(data)

file(GLOB MODEL_TORCH_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/net/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/train/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp)
add_library(model STATIC ${MODEL_TORCH_SOURCES} $<TARGET_OBJECTS:model_data>)
target_include_directories(model PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(model PRIVATE ${MOTION_WARNINGS})
# torch is PRIVATE: users of `model` (server, tools) see only torch-free headers unless they
# include a torch header themselves and link torch explicitly.
target_link_libraries(model
  PUBLIC nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE ${TORCH_LIBRARIES} PNG::PNG fmt::fmt)

add_subdirectory(tools)
