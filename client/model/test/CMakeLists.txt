vicx_client_test(vicx_model_tools_test
  SOURCES eval_translation_test.cc
  LIBS vicx_model_tools vicx_data_tools nlohmann_json::nlohmann_json)
