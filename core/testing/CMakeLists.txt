# core/testing: helpers the tests of every folder share (scratch directories, running a
# program, tiny V2T-ICON models). Header-only; never linked into a program.
add_library(vicx_testing INTERFACE)
target_include_directories(vicx_testing INTERFACE ${PROJECT_SOURCE_DIR})
# Meta-World's scene files are test data beside the repository (metaworld_assets.h).
target_compile_definitions(vicx_testing INTERFACE
                           VICX_METAWORLD_ASSETS="${PROJECT_SOURCE_DIR}/../shared/metaworld-assets")
