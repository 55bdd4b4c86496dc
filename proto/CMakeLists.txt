# proto: the wire contract (package vicx.v1): the generated code, and vicx_wire, the one codec
# of images <-> wire frames that the server, the clients and vicx-videogen share. The .proto
# files are the source of truth and are all a client in another language needs.
set(VICX_PROTOS vicx/v1/frames.proto vicx/v1/translator.proto vicx/v1/planner.proto
                grpc/health/v1/health.proto)
set(VICX_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${VICX_PROTO_OUT})

set(generated)
foreach(p ${VICX_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" stem ${p})
  set(outs ${VICX_PROTO_OUT}/${stem}.pb.cc ${VICX_PROTO_OUT}/${stem}.pb.h
           ${VICX_PROTO_OUT}/${stem}.grpc.pb.cc ${VICX_PROTO_OUT}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc
            --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
            --cpp_out=${VICX_PROTO_OUT}
            --grpc_out=${VICX_PROTO_OUT}
            --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
            ${p}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${p}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "protoc ${p}")
  list(APPEND generated ${outs})
endforeach()

add_library(vicx_proto ${generated})
# Generated code is not ours to keep -Wextra clean.
target_compile_options(vicx_proto PRIVATE -w)
target_include_directories(vicx_proto PUBLIC ${VICX_PROTO_OUT})
target_link_libraries(vicx_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

add_library(vicx_wire frame_codec.cc)
target_link_libraries(vicx_wire PUBLIC vicx_proto vicx_image)

# Its tests are in server/test/frame_codec_test.cc (they share the server's test frames).
