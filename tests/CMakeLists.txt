# Integration tests, developer tools and benchmark programs.

add_subdirectory(fuzz)

# Developer tool: one task's expert over seeds, with an optional PNG strip of the rollout.
add_executable(expert_check bench/expert_check.cc)
target_link_libraries(expert_check PRIVATE vicx_sim)

# Benchmark program (not a test): PID replay of the experts' true states per task,
# `build/tests/replay_bench [--seeds 20]`.
add_executable(replay_bench bench/replay_bench.cc)
target_link_libraries(replay_bench PRIVATE vicx_cli vicx_sim)

# Benchmark program (not a test): `build/tests/sim_bench`.
add_executable(sim_bench bench/sim_bench.cc)
target_link_libraries(sim_bench PRIVATE vicx_data_tools)

# A Python user reads the dataset with numpy alone (Debian's python3-numpy).
find_program(SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(SYSTEM_PYTHON3)
  add_test(NAME DatasetNumpyReader
           COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python/dataset_numpy_test.py
                   $<TARGET_FILE:vicx> ${VICX_TEST_TMP})
  # ... and the shipped model's weights, as the standard safetensors layout.
  foreach(model v2t-icon-cpu v2t-icon-pose-cnn)
    add_test(NAME ShippedModelSafetensorsNumpy.${model}
             COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python/safetensors_numpy_test.py
                     ${PROJECT_SOURCE_DIR}/models/${model})
  endforeach()
  # Debian's python3-grpcio calls vicx-server with messages generated from proto/ alone.
  add_test(NAME GrpcWireCompatibility
           COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python/grpc_wire_test.py
                   $<TARGET_FILE:vicx-server> $<TARGET_FILE:make_tiny_bundle>
                   $<TARGET_FILE:protobuf::protoc> ${PROJECT_SOURCE_DIR}/proto ${VICX_TEST_TMP})
  set_tests_properties(GrpcWireCompatibility PROPERTIES TIMEOUT 120)
  # deploy/: Kubernetes manifests, systemd unit and Dockerfile checked offline against the
  # binaries' flags (Debian's python3-yaml).
  add_test(NAME DeployManifests
           COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python/deploy_manifests_test.py
                   ${PROJECT_SOURCE_DIR}/deploy $<TARGET_FILE:vicx-server>
                   $<TARGET_FILE:vicx-videogen> $<TARGET_FILE:vicx>)
endif()

# Retrieval quality on held-out episodes (benchmark program, not a test).
add_executable(retrieval_quality_bench bench/retrieval_quality_bench.cc)
target_link_libraries(retrieval_quality_bench PRIVATE vicx_data)

# Benchmark program (not a test): ms per frame of every encoder, pose-cnn on each kernel set,
# `build/tests/encoder_speed_bench --frames DIR`.
add_executable(encoder_speed_bench bench/encoder_speed_bench.cc)
target_link_libraries(encoder_speed_bench PRIVATE vicx_cli vicx_encoders vicx_linalg)

# Benchmark program (not a test): the learned arm segmenter in process and through a server,
# `build/tests/segmenter_speed_bench --frames DIR --segmenter DIR [--server HOST:PORT]`.
add_executable(segmenter_speed_bench bench/segmenter_speed_bench.cc)
target_link_libraries(segmenter_speed_bench
  PRIVATE vicx_cli vicx_segmenter vicx_linalg vicx_translator_client vicx_wire)

# Benchmark program (not a test): exact store search vs FAISS flat / HNSW,
# `build/tests/retrieval_speed_bench --store DIR`.
add_executable(retrieval_speed_bench bench/retrieval_speed_bench.cc)
target_link_libraries(retrieval_speed_bench PRIVATE vicx_ann ${CMAKE_DL_LIBS})

# Benchmark program (not a test): the Eigen V2T-ICON engine against the LibTorch model,
# `build/tests/engine_speed_bench [--model DIR]`. Needs the trainer's LibTorch build.
if(VICX_WITH_TRAINER)
  find_library(OPENBLAS_LIBRARY NAMES openblas REQUIRED)
  add_executable(engine_speed_bench bench/engine_speed_bench.cc)
  target_link_libraries(engine_speed_bench PRIVATE vicx_train ${OPENBLAS_LIBRARY})
endif()

# Benchmark program (not a test): vicx-server under mixed, hostile load for 10 minutes,
# `build/tests/server_soak_bench [--seconds 600]`.
add_executable(server_soak_bench bench/server_soak_bench.cc)
target_link_libraries(server_soak_bench PRIVATE vicx_eval vicx_server_testing)
target_compile_definitions(server_soak_bench PRIVATE VICX_SERVER="$<TARGET_FILE:vicx-server>")
add_dependencies(server_soak_bench vicx-server)

# End to end: vicx eval with vicx-server and vicx-videogen as separate processes on loopback;
# the server under load at its limits; vicx translate on video files.
add_executable(vicx_e2e_test eval_e2e_test.cc server_load_test.cc translate_cli_test.cc)
target_link_libraries(vicx_e2e_test PRIVATE vicx_eval vicx_server_testing GTest::gtest_main)
target_compile_definitions(vicx_e2e_test PRIVATE VICX_BIN="$<TARGET_FILE:vicx>"
                           VICX_VIDEOGEN="$<TARGET_FILE:vicx-videogen>"
                           VICX_SERVER="$<TARGET_FILE:vicx-server>"
                           VICX_PROMPTS="${PROJECT_SOURCE_DIR}/models/prompts")
add_dependencies(vicx_e2e_test vicx vicx-server vicx-videogen)
gtest_discover_tests(vicx_e2e_test PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}"
                     TIMEOUT 300)
