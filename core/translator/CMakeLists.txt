# core/translator: a whole video -> one robot state per frame: the frozen encoder, reference
# retrieval (and the context gate's re-ranking), model windows, blending and the gripper head.
vicx_core_library(vicx_translator translator.cc)
target_link_libraries(vicx_translator
  PUBLIC vicx_calibration
  PRIVATE nlohmann_json::nlohmann_json)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
