#pragma once
// Eigen, for every file that uses it: GCC 12 reports `__m512 __Y = __Y;` inside its own AVX-512
// intrinsics (avx512fintrin.h) as maybe-uninitialized wherever Eigen's packets inline them
// (GCC bug 105593, fixed in 13): silenced for those headers only, by including them first
// under the pragma.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#include <Eigen/Dense>
#pragma GCC diagnostic pop
