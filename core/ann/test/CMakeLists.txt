vicx_core_test(vicx_ann_test SOURCES ann_index_test.cc LIBS vicx_ann OpenMP::OpenMP_CXX)
