vicx_core_test(vicx_base_test
  SOURCES file_util_test.cc flags_test.cc npy_test.cc safetensors_test.cc sha256_test.cc
          parallel_runs_test.cc stats_test.cc
  LIBS vicx_base nlohmann_json::nlohmann_json)
