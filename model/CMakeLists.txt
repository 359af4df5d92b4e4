# Library `model`: motion data, the networks, training, generation, evaluation. No gRPC.
add_subdirectory(data)

# The torch-free part of generation: the manifest, the shared Generator logic and the native
# engine (model/runtime). Built without torch's include paths, so a torch header here fails to
# compile. Together with model_data they make `model_inference`, all that motion-server links.
set(MODEL_TORCH_FREE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/net/model_config.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/net/pose_shape.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/train/train_config.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/model_spec.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/generator_base.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/latent_noise.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/motion_filters.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/pose_search.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/foot_lock.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/leg_ik.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/retarget.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/rig_names.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/rig_preset.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/output_space.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/steering.cpp)
file(GLOB MODEL_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/runtime/*.cpp)
find_package(BLAS REQUIRED)
find_package(ZLIB REQUIRED)
find_package(fmt REQUIRED)
add_library(model_runtime OBJECT ${MODEL_TORCH_FREE_SOURCES} ${MODEL_RUNTIME_SOURCES})
target_include_directories(model_runtime PUBLIC ${PROJECT_SOURCE_DIR})
# -O3: GCC vectorises the element-wise layer loops only above -O2 (docs/PERFORMANCE.md).
target_compile_options(model_runtime PRIVATE ${MOTION_WARNINGS} -O3)
# The layer kernels may fuse multiply-adds (ISO C++ mode turns contraction off): FMA rounds once.
set_source_files_properties(runtime/native_layers.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=fast)
target_link_libraries(model_runtime PUBLIC nlohmann_json::nlohmann_json fmt::fmt ZLIB::ZLIB ${BLAS_LIBRARIES})

file(GLOB MODEL_TORCH_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/net/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/train/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/generate/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp)
list(REMOVE_ITEM MODEL_TORCH_SOURCES ${MODEL_TORCH_FREE_SOURCES})

# The torch-free half of `model` in one archive (the object libraries' files land here once;
# their usage requirements pass on to whoever links it).
add_library(model_inference STATIC)
target_link_libraries(model_inference PUBLIC model_data model_runtime)

add_library(model STATIC ${MODEL_TORCH_SOURCES})
target_include_directories(model PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(model PRIVATE ${MOTION_WARNINGS})
# torch is PRIVATE: users of `model` (the tools, tests) see only torch-free headers unless they
# include a torch header themselves and link torch explicitly.
target_link_libraries(model
  PUBLIC model_inference nlohmann_json::nlohmann_json Threads::Threads ZLIB::ZLIB ${BLAS_LIBRARIES}
  PRIVATE ${TORCH_LIBRARIES} PNG::PNG fmt::fmt)

add_subdirectory(tools)
