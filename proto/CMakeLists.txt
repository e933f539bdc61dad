# tryon_proto: generated C++ for the public API and the standard health service.
set(TRYON_PROTOS
  ${CMAKE_CURRENT_SOURCE_DIR}/tryon/v1/tryon.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto)
set(TRYON_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${TRYON_PROTO_OUT})
get_target_property(TRYON_GRPC_PLUGIN gRPC::grpc_cpp_plugin LOCATION)

set(TRYON_PROTO_SRCS)
foreach(proto ${TRYON_PROTOS})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${proto})
  string(REGEX REPLACE "\\.proto$" "" stem ${rel})
  set(outs ${TRYON_PROTO_OUT}/${stem}.pb.cc ${TRYON_PROTO_OUT}/${stem}.pb.h
           ${TRYON_PROTO_OUT}/${stem}.grpc.pb.cc ${TRYON_PROTO_OUT}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${TRYON_PROTO_OUT} --grpc_out=${TRYON_PROTO_OUT}
      --plugin=protoc-gen-grpc=${TRYON_GRPC_PLUGIN} ${rel}
    DEPENDS ${proto} protobuf::protoc
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "protoc ${rel}")
  list(APPEND TRYON_PROTO_SRCS ${TRYON_PROTO_OUT}/${stem}.pb.cc ${TRYON_PROTO_OUT}/${stem}.grpc.pb.cc)
endforeach()

add_library(tryon_proto STATIC ${TRYON_PROTO_SRCS})
target_include_directories(tryon_proto PUBLIC ${TRYON_PROTO_OUT})
target_link_libraries(tryon_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not ours to warn about.
target_compile_options(tryon_proto PRIVATE -w)
