// How many threads the math libraries under core (OpenBLAS, Eigen) may use.
//
// A service runs many requests at once, each on its own thread; if every GEMM also fanned out to
// all cores, the threads would oversubscribe the machine. Servers and benchmarks call this once
// at start (usually with 1) and parallelise across requests instead.
#pragma once

namespace vicx {

// Sets OpenBLAS's and Eigen's thread counts (n >= 1).
void SetMathThreads(int n);

}  // namespace vicx
