#pragma once
// Central differences against an analytic gradient, in double precision (h = 1e-6, relative
// tolerance 1e-5): the check every network, loss and learner piece gets.
#include <gtest/gtest.h>

#include "nn/eigen.h"
#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

namespace poce::testing {

// Compares an analytic gradient with central differences of `loss` over `x` in place.
inline void expect_gradient(const std::function<double()>& loss, double* x, Eigen::Index n, const double* analytic,
                     const std::string& what, Eigen::Index stride = 1) {
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < n; i += stride) {
    const double saved = x[i];
    x[i] = saved + h;
    const double up = loss();
    x[i] = saved - h;
    const double down = loss();
    x[i] = saved;
    const double numeric = (up - down) / (2 * h);
    ASSERT_NEAR(analytic[i], numeric, 1e-5 * std::max(1.0, std::fabs(numeric))) << what << " element " << i;
  }
}

}  // namespace poce::testing
