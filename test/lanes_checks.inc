// The packet-level checks of test_batch.cpp ("the vectorised barrier derivative…"), compiled once
// per instruction set of the build like the library's kernels (core/simd_foreach.hpp), so each
// set's packets are checked where the CPU runs them. No include guard, no includes.

/// Worst errors of one set's packets against std:: (see the test).
inline LanesErrors check_lanes(const BarrierParams& p, const Eigen::ArrayXd& x, const Eigen::ArrayXd& z) {
  using L = DoublePacket;
  constexpr int lanes = kDoubleLanes;
  LanesErrors r;
  r.lanes = lanes;
  const BarrierPotential pot(p);
  for (int k = 0; k + lanes <= x.size(); k += lanes) {
    const BarrierLanes<L> b(p, load<L>(x.data() + k));
    double d[lanes], e[lanes], lp[lanes];
    store(d, b.d);
    store(e, b.e);
    store(lp, log1p_unit(b.e));
    for (int j = 0; j < lanes; ++j) {
      const double xk = x[k + j];
      const double want = pot.derivative(xk);
      const double got = xk < p.cutoff ? d[j] : 0.0;
      r.worst = std::max(r.worst, std::abs(got - want) / std::max(1.0, std::abs(want)));
      const BarrierLanes<double> one(p, xk);  // the double (tail) path gives the same values
      r.worst = std::max(r.worst, std::abs(one.d - d[j]) / std::max(1.0, std::abs(d[j])));
      r.worst_log = std::max(r.worst_log, std::abs(lp[j] - std::log1p(e[j])) / std::max(std::log1p(e[j]), 1e-300));
      r.smallest_e = std::min(r.smallest_e, e[j]);
    }
  }
  for (int k = 0; k + lanes <= z.size(); k += lanes) {
    double e[lanes];
    store(e, exp_nonpositive(load<L>(z.data() + k)));
    for (int j = 0; j < lanes; ++j) r.worst_exp = std::max(r.worst_exp, std::abs(e[j] - std::exp(z[k + j])) / std::exp(z[k + j]));
  }
  double e[lanes];
  store(e, exp_nonpositive(ep::pset1<L>(-1e6)));
  r.far_exp = e[0];
  return r;
}
