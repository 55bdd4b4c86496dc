vicx_core_test(vicx_data_test
  SOURCES dataset_test.cc store_test.cc
  LIBS vicx_data nlohmann_json::nlohmann_json)
# The learned encoders' shipped weights in models/ are read from the source tree.
target_compile_definitions(vicx_data_test PRIVATE VICX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
