// Hand-vectorised linear algebra for the thin products of inference: linear layers on packed
// weights, and GELU. The V2T-ICON engine (core/v2t) runs its layers on them, and the reference
// store (core/data) scores its entries against a request's queries with them.
//
// At batch 1 the engine's products are thin: 25 query rows (or 125 reference rows) against
// 128 x 384 .. 1280 x 128 weights. A BLAS call repacks both operands on every call, and with so
// few rows that packing of the weights costs about as much as the multiply itself (a quarter
// of a batch-1 forward went to OpenBLAS's copy routines under perf). Here the weights are laid
// out in 16-column panels once, when the model is loaded, and a register-tiled AVX-512 or
// AVX2/FMA kernel reads them as they are; bias and the residual add happen in the same pass.
// GELU (exact, as PyTorch's default) is the next largest cost and gets the same vector width.
// The store's search is the same shape turned around: a few queries packed as the "weights",
// and the store's rows, read in place, as the rows; BLAS would copy every store row into its
// own packed layout first, a second pass over memory the search is bound by.
//
// The kernels are chosen at run time: the build targets baseline x86-64, so the vector code is
// compiled for its own functions alone (target attributes, no Eigen inside them) and only
// called on a CPU that has the instructions. Elsewhere, or when the caller asks for it, the
// same calls are Eigen code on the unpacked weights (OpenBLAS products, as in every core library).
#pragma once

#include <cstddef>
#include <vector>

namespace vicx::linalg {

inline constexpr int kPanelWidth = 16;

// W [out, in] and b [out] of one linear layer, packed: panel p holds output columns
// p*16 .. p*16+15, as in rows of 16 consecutive floats, zero-padded past `out`.
struct PackedLinear {
  int in = 0, out = 0;
  std::vector<float> panels;  // [ceil(out / 16)][in][16]
  std::vector<float> bias;    // [ceil(out / 16) * 16], zero-padded
  std::vector<float> weight;  // W itself, [out, in] row-major: the fallback's operand
};

// Packs W (row r at w + r * ldw, `in` floats) and b (may be null: zero bias).
PackedLinear PackLinear(const float* w, int ldw, const float* b, int out, int in);

enum class LinearMode {
  kStore,       // y = x W^T + b
  kAccumulate,  // y += x W^T + b (a residual connection)
};

// Rows r < rows: y[r * ldy .. + out) from x[r * ldx .. + in). x and y must not overlap.
void ApplyLinear(const PackedLinear& l, const float* x, int rows, int ldx, float* y, int ldy,
                 LinearMode mode);

// y = 0.5 x (1 + erf(x / sqrt 2)) over x[0 .. n), in place; absolute error below 2e-6 for
// |x| <= 10 (the vector kernels' erf is accurate to about 2e-7, Eigen's to about 2e-6).
void GeluInPlace(float* x, size_t n);

enum class KernelSet {
  kAuto,    // the widest of the kernels below that the CPU has
  kAvx512,  // packed, AVX-512F
  kAvx2,    // packed, AVX2 + FMA
  kEigen,   // the Eigen product on the unpacked weights (the reference the others are tested
            // against, and what runs on any other CPU)
};

// Whether this CPU (and build) can run `k`; kAuto and kEigen always can.
bool KernelSetAvailable(KernelSet k);
// Process-wide choice for ApplyLinear and GeluInPlace (default kAuto; a kernel the CPU lacks means
// kEigen). For tests and the speed benchmark.
void SetKernelSet(KernelSet k);
// The kernels that run now: "avx512", "avx2-fma" or "eigen".
const char* ActiveKernelSet();

}  // namespace vicx::linalg
