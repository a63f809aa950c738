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
