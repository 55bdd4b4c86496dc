vicx_client_test(vicx_tools_test SOURCES index_test.cc LIBS vicx_data_tools vicx_data)
