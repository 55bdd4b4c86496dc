# client: everything that calls the services or runs the simulator around them. One library per
# folder, each depending only on those above it:
#   rpc       what another program links: TranslatorClient, the video planner contract and its
#             gRPC and HTTP clients, their wire codecs
#   loop      the closed loop (Algorithm 2): planners' oracle, degradation, plan translators
#   data      expert datasets: vicx collect, vicx demo
#   eval      the evaluation harness: grid, run log, metrics, report, videos, local services,
#             the load bench
#   model     the tools that make and measure model files: vicx-train (model/train/, LibTorch),
#             calibrate-gate, fit-gripper, eval-translation
#   videogen  vicx-videogen, the oracle behind the vicx.v1.VideoPlanner contract
#   tools     the `vicx` program: each verb parses its flags and calls one of the above

# A client folder's tests: one executable, registered with CTest; VICX_BIN and VICX_PROMPTS name
# the built `vicx` and the shipped prompts for tests that run the real program.
function(vicx_client_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} vicx_testing GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE VICX_BIN="$<TARGET_FILE:vicx>"
                             VICX_PROMPTS="${PROJECT_SOURCE_DIR}/models/prompts")
  add_dependencies(${name} vicx)
  gtest_discover_tests(${name} PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}")
endfunction()

add_subdirectory(rpc)
add_subdirectory(loop)
add_subdirectory(data)
add_subdirectory(eval)
add_subdirectory(model)
add_subdirectory(videogen)
add_subdirectory(tools)
