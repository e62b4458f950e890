# mmst_proto: the generated protobuf and gRPC code of proto/mmst/v1/predictor.proto.
set(PROTO_FILE ${CMAKE_CURRENT_SOURCE_DIR}/mmst/v1/predictor.proto)
set(GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(GEN_SRCS ${GEN}/mmst/v1/predictor.pb.cc ${GEN}/mmst/v1/predictor.grpc.pb.cc)
set(GEN_HDRS ${GEN}/mmst/v1/predictor.pb.h ${GEN}/mmst/v1/predictor.grpc.pb.h)
add_custom_command(
  OUTPUT ${GEN_SRCS} ${GEN_HDRS}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GEN}
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${GEN} --grpc_out=${GEN}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${PROTO_FILE}
  DEPENDS ${PROTO_FILE}
  COMMENT "protoc mmst/v1/predictor.proto")
add_library(mmst_proto STATIC ${GEN_SRCS})
target_include_directories(mmst_proto SYSTEM PUBLIC ${GEN})
target_link_libraries(mmst_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
add_library(mmst::proto ALIAS mmst_proto)

# grpc.health.v1 client stubs (the server uses gRPC's built-in health service).
set(HEALTH_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto)
set(HEALTH_SRCS ${GEN}/grpc/health/v1/health.pb.cc ${GEN}/grpc/health/v1/health.grpc.pb.cc)
add_custom_command(
  OUTPUT ${HEALTH_SRCS} ${GEN}/grpc/health/v1/health.pb.h ${GEN}/grpc/health/v1/health.grpc.pb.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GEN}
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${GEN} --grpc_out=${GEN}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${HEALTH_PROTO}
  DEPENDS ${HEALTH_PROTO}
  COMMENT "protoc grpc/health/v1/health.proto")
add_library(mmst_health_proto STATIC ${HEALTH_SRCS})
target_include_directories(mmst_health_proto SYSTEM PUBLIC ${GEN})
target_link_libraries(mmst_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
add_library(mmst::health_proto ALIAS mmst_health_proto)
