# Integration tests, developer tools and benchmark programs.
add_executable(expert_check bench/expert_check.cc)
target_link_libraries(expert_check PRIVATE vicx_sim vicx_core)
