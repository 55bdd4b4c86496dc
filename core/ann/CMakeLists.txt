# core/ann: approximate nearest-neighbour search on FAISS (see ann_index.h).
