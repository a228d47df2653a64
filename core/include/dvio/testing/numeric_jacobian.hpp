// SDK test tools: the Jacobian of a measurement function by central differences, perturbing each
// state variable through its own boxplus (the error the filter uses: R = R̂ Exp(δθ) for a rotation,
// additive otherwise), so a plugin test never writes its own perturbation.
//
//   const Eigen::MatrixXd J = dvio::testing::numericJacobian([&] { return model(state).h; }, lin.variables());
//   const auto c = dvio::testing::compareJacobian(lin, [&] { return model(state).h; });
//   EXPECT_LT(c.max_relative_error, 1e-6) << c.report;
//
// The function must read the variables' current values (value(), quat(), R(), p()); the
// perturbation moves the value only and restores it exactly afterwards.  It is a kernel-side
// tool: the variables are read-only handles (Linearization's keys), perturbed with the kernel's
// passkey (kernelAccessForTests(), linked from dvio::core), never from a plugin.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/linearization.hpp"
#include "dvio/variable.hpp"
#include "dvio/visibility.hpp"

namespace dvio::testing {

// kernelAccessForTests(): the kernel's passkey for the test tools (declared in variable.hpp, defined in
// dvio::core: a plugin, built against the header-only SDK, has none).

/// ∂f/∂δx over the error of `vars` (columns in their order, each variable->size() wide).
/// f() returns the predicted measurement as an Eigen vector.
template <class F>
Eigen::MatrixXd numericJacobian(F&& f, const std::vector<VariableConstPtr>& vars, double h = 1e-6) {
  const KernelAccess key = kernelAccessForTests();
  const Eigen::VectorXd f0 = f();
  int cols = 0;
  for (const auto& v : vars) cols += v->size();
  Eigen::MatrixXd J(f0.size(), cols);
  int c = 0;
  for (const auto& cv : vars) {
    // Every Variable is made non-const (the kernel takes VariablePtr); its handles are const views.
    Variable* v = const_cast<Variable*>(cv.get());  // NOLINT(cppcoreguidelines-pro-type-const-cast)
    for (int i = 0; i < v->size(); ++i, ++c) {
      Eigen::VectorXd d = Eigen::VectorXd::Zero(v->size());
      d(i) = h;
      // x ⊞ (+h e_i), then back with ⊞ (−h e_i): Exp(h e)·Exp(−h e) = I, so the value is restored
      // to rounding; likewise for the minus side.
      v->boxplus(key, d);
      const Eigen::VectorXd fp = f();
      v->boxplus(key, -d);
      v->boxplus(key, -d);
      const Eigen::VectorXd fm = f();
      v->boxplus(key, d);
      J.col(c) = (fp - fm) / (2.0 * h);
    }
  }
  return J;
}

struct JacobianComparison {
  double max_relative_error = 0.0;  ///< max over the blocks of |J_block − N_block| / max(|N_block|, floor)
  std::string worst;                ///< name of the variable with the largest error
  std::string report;               ///< every block's error, for a failing test's message
};

/// Compares each block of `lin` (analytic, bound to its variable) with the numeric Jacobian of
/// the prediction h() through the same variables.  The residual is r = z − h, so H = ∂h/∂δx.
template <class F>
JacobianComparison compareJacobian(const Linearization& lin, F&& h_of, double h = 1e-6, double floor = 1e-9) {
  const Eigen::MatrixXd N = numericJacobian(h_of, lin.variables(), h);
  JacobianComparison out;
  std::ostringstream rep;
  for (const auto& v : lin.variables()) {
    const int c = lin.column(v);
    const Eigen::MatrixXd a = lin.H().middleCols(c, v->size());
    const Eigen::MatrixXd n = N.middleCols(c, v->size());
    const double e = (a - n).norm() / std::max(n.norm(), floor);
    rep << v->name() << ": relative error " << e << "\n  analytic " << a.format(Eigen::IOFormat(6, 0, ", ", "; "))
        << "\n  numeric  " << n.format(Eigen::IOFormat(6, 0, ", ", "; ")) << "\n";
    if (e > out.max_relative_error || out.worst.empty()) {
      out.max_relative_error = std::max(out.max_relative_error, e);
      if (e >= out.max_relative_error) out.worst = v->name();
    }
  }
  out.report = rep.str();
  return out;
}

}  // namespace dvio::testing
