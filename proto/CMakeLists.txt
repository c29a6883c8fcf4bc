# The wire format: C++ classes for the project, Python modules for readers in other languages.
set(PROTO_FILES ${CMAKE_CURRENT_SOURCE_DIR}/poce/shard.proto ${CMAKE_CURRENT_SOURCE_DIR}/poce/checkpoint.proto
                ${CMAKE_CURRENT_SOURCE_DIR}/poce/policy.proto)
set(PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR})
add_custom_command(
  OUTPUT ${PROTO_OUT}/poce/shard.pb.cc ${PROTO_OUT}/poce/shard.pb.h ${PROTO_OUT}/python/poce/shard_pb2.py
         ${PROTO_OUT}/poce/checkpoint.pb.cc ${PROTO_OUT}/poce/checkpoint.pb.h
         ${PROTO_OUT}/poce/policy.pb.cc ${PROTO_OUT}/poce/policy.pb.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROTO_OUT}/python
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
          --cpp_out=${PROTO_OUT} --python_out=${PROTO_OUT}/python ${PROTO_FILES}
  DEPENDS ${PROTO_FILES}
  COMMENT "protoc poce/*.proto")
add_library(poce_proto STATIC ${PROTO_OUT}/poce/shard.pb.cc ${PROTO_OUT}/poce/checkpoint.pb.cc ${PROTO_OUT}/poce/policy.pb.cc)
target_include_directories(poce_proto PUBLIC ${PROTO_OUT})
target_link_libraries(poce_proto PUBLIC protobuf::libprotobuf)
target_compile_options(poce_proto PRIVATE -w)
set(POCE_PYTHON_PROTO_DIR ${PROTO_OUT}/python PARENT_SCOPE)
