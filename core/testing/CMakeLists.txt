# core/testing: helpers the tests of every folder share (scratch directories, running a
# program, tiny V2T-ICON models). Header-only; never linked into a program.
add_library(vicx_testing INTERFACE)
target_include_directories(vicx_testing INTERFACE ${PROJECT_SOURCE_DIR})
