# Generated protobuf + gRPC code. mmst_proto: mmst/v1/predictor.proto (the API);
# mmst_health_proto: grpc/health/v1/health.proto client stubs (the server uses gRPC's built-in
# health service).
set(GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)

# mmst_grpc_library(TARGET PROTO_PATH): protoc + the gRPC plugin on one .proto below this folder.
function(mmst_grpc_library target proto)
  get_filename_component(stem ${proto} NAME_WE)
  get_filename_component(dir ${proto} DIRECTORY)
  set(out ${GEN}/${dir}/${stem})
  add_custom_command(
    OUTPUT ${out}.pb.cc ${out}.pb.h ${out}.grpc.pb.cc ${out}.grpc.pb.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${GEN}
    COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${GEN} --grpc_out=${GEN}
            --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    COMMENT "protoc ${proto}")
  add_library(${target} STATIC ${out}.pb.cc ${out}.grpc.pb.cc)
  target_include_directories(${target} SYSTEM PUBLIC ${GEN})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf gRPC::grpc++)
endfunction()

mmst_grpc_library(mmst_proto mmst/v1/predictor.proto)
add_library(mmst::proto ALIAS mmst_proto)
mmst_grpc_library(mmst_health_proto grpc/health/v1/health.proto)
add_library(mmst::health_proto ALIAS mmst_health_proto)
