# Fuzz targets for every parser of outside input (README, "Reliability and security suite").
# With -DVICX_FUZZ=ON (clang) each links libFuzzer; otherwise each links fuzz_driver.cc, which
# replays the committed corpus, and the replay is a ctest in every build.
set(VICX_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(vicx_fuzz_target name)
  add_executable(fuzz_${name} ${name}_fuzz.cc)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  if(VICX_FUZZ)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(fuzz_${name} PRIVATE fuzz_driver.cc)
    add_test(NAME FuzzCorpus.${name} COMMAND fuzz_${name} ${VICX_FUZZ_CORPUS}/${name})
  endif()
  set_property(GLOBAL APPEND PROPERTY VICX_FUZZ_TARGETS fuzz_${name})
endfunction()

vicx_fuzz_target(frames vicx_wire)
vicx_fuzz_target(model vicx_v2t)
vicx_fuzz_target(calibration vicx_calibration)
vicx_fuzz_target(store vicx_data)
vicx_fuzz_target(http_plan vicx_http_wire)
vicx_fuzz_target(encoder vicx_encoders)
vicx_fuzz_target(segmenter vicx_segmenter)

get_property(fuzz_targets GLOBAL PROPERTY VICX_FUZZ_TARGETS)
add_custom_target(fuzzers DEPENDS ${fuzz_targets})

# Writes the seed corpus from our own writers (run once; the output is committed):
#   build/tests/fuzz/make_fuzz_seeds tests/fuzz/corpus
if(NOT VICX_FUZZ)
  add_executable(make_fuzz_seeds make_fuzz_seeds.cc)
  target_link_libraries(make_fuzz_seeds PRIVATE vicx_wire vicx_calibration vicx_testing nlohmann_json::nlohmann_json
                        opencv_core opencv_imgcodecs)
endif()
