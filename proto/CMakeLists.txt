# ratem_proto: C++ code generated from the wire protocol and the snapshot
# format. Generated code is not held to the project's warning flags; its
# headers are a SYSTEM include so that they raise none in the code using them.

add_library(ratem_proto STATIC)
protobuf_generate(TARGET ratem_proto LANGUAGE cpp
                  PROTOS ratem.proto snapshot.proto datagram_log.proto
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(ratem_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(ratem_proto PUBLIC protobuf::libprotobuf)

# ratem_pb2.py: the wire protocol for Python clients (scripts/python/
# ratem_client.py), generated into ${CMAKE_CURRENT_BINARY_DIR}/python with the
# protoc that generates the C++ code, so that it matches Debian's
# python3-protobuf of the same release.
set(RATEM_PYTHON_PROTO_DIR ${CMAKE_CURRENT_BINARY_DIR}/python)
add_custom_command(
  OUTPUT ${RATEM_PYTHON_PROTO_DIR}/ratem_pb2.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${RATEM_PYTHON_PROTO_DIR}
  COMMAND protobuf::protoc --python_out=${RATEM_PYTHON_PROTO_DIR}
          -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/ratem.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ratem.proto protobuf::protoc
  COMMENT "Generating the Python module ratem_pb2.py"
  VERBATIM)
add_custom_target(ratem_proto_python ALL DEPENDS ${RATEM_PYTHON_PROTO_DIR}/ratem_pb2.py)
