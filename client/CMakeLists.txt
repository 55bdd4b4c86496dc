# client: the `vicx` command-line tool (collect, demo, ...) over sim + core.
add_executable(vicx_dev dev_main.cc)
target_link_libraries(vicx_dev PRIVATE vicx_sim vicx_core)
