# mmst_wire: the wire codec, both directions, and the rules of the protocol: requests -> feature
# inputs (request_decoder, within limits), feature inputs -> requests (request_encoder), answers
# -> messages and back (response), and the text that reaches callers (status_text). No torch.
add_library(mmst_wire STATIC request_decoder.cc request_encoder.cc response.cc status_text.cc)
target_include_directories(mmst_wire PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_wire PUBLIC mmst::proto mmst::features absl::status absl::statusor
  PRIVATE mmst::warnings)
add_library(mmst::wire ALIAS mmst_wire)
