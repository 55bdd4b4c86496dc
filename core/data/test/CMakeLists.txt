vicx_core_test(vicx_data_test
  SOURCES dataset_test.cc store_test.cc
  LIBS vicx_data nlohmann_json::nlohmann_json)
