vicx_client_test(vicx_eval_test
  SOURCES eval_metrics_test.cc eval_test.cc run_video_test.cc
  LIBS vicx_eval nlohmann_json::nlohmann_json)
