#include "core/base/math_threads.h"

#include <algorithm>

#include <Eigen/Core>

extern "C" void openblas_set_num_threads(int num_threads);

namespace vicx {

void SetMathThreads(int n) {
  n = std::max(n, 1);
  openblas_set_num_threads(n);
  Eigen::setNbThreads(n);
}

}  // namespace vicx
