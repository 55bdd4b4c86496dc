vicx_client_test(vicx_loop_test SOURCES closed_loop_test.cc LIBS vicx_loop)
