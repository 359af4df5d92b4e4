# The server's dependency direction, checked where linking cannot catch it (gRPC's and
# protobuf's headers are on the system include path):
#   transport -> jobs -> engine -> operations; engine and operations name no gRPC or protobuf,
#   jobs no gRPC.
# cmake -DSERVER_DIR=<repo>/server -P layering.cmake
set(rpc "#include [<\"](grpc|grpcpp)/|\\.grpc\\.pb\\.h\"")
set(proto "#include [<\"]google/protobuf/|\\.pb\\.h\"")
set(above_jobs "#include \"server/(transport/|server\\.h)")
set(above_engine "#include \"server/(jobs|transport)/|#include \"server/server\\.h\"")
set(above_operations "#include \"server/(engine|jobs|transport)/|#include \"server/server\\.h\"")

set(failures "")
# forbid(FOLDER REGEX WHAT): no file of server/FOLDER has a line matching REGEX.
function(forbid folder regex what)
  file(GLOB files ${SERVER_DIR}/${folder}/*.h ${SERVER_DIR}/${folder}/*.cpp)
  if(NOT files)
    set(failures "${failures}server/${folder}/ has no sources\n" PARENT_SCOPE)
    return()
  endif()
  foreach(f ${files})
    file(STRINGS ${f} hits REGEX "${regex}")
    foreach(hit ${hits})
      file(RELATIVE_PATH rel ${SERVER_DIR}/.. ${f})
      set(failures "${failures}${rel}: ${what}: ${hit}\n")
    endforeach()
  endforeach()
  set(failures "${failures}" PARENT_SCOPE)
endfunction()

forbid(operations "${rpc}" "gRPC in operations")
forbid(operations "${proto}" "protobuf in operations")
forbid(operations "${above_operations}" "operations includes a layer above it")
forbid(engine "${rpc}" "gRPC in the engine")
forbid(engine "${proto}" "protobuf in the engine")
forbid(engine "${above_engine}" "the engine includes a layer above it")
forbid(jobs "${rpc}" "gRPC in jobs")
forbid(jobs "${above_jobs}" "jobs include a layer above them")

if(failures)
  message(FATAL_ERROR "server layering:\n${failures}")
endif()
message(STATUS "server layering: ok")
