// Every core template explicitly instantiated once, so every member compiles (Sophus style).
#include <fabrics/core/core.hpp>

#include <catch2/catch.hpp>

namespace fabrics {
template struct Spec<1>;
template struct Spec<3>;
template struct Spec<6>;
template struct Spec<7>;
template struct CanonicalSpec<7>;
template struct Workspace<6>;
template struct Workspace<7>;
template struct TaskState<3, 7>;
template struct JointState<6>;
template class LogCoshPotential<3>;
template class LogCoshPotential<7>;
template class IsotropicEnergy<6>;
template class IsotropicEnergy<7>;
template class TanhMassEnergy<3>;
template class PotentialGeometry<LogCoshPotential<3>>;
template class PotentialGeometry<BarrierPotential>;
template class Term<AttractorGeometry<3>, TanhMassEnergy<3>>;
template class Term<BarrierGeometry, BarrierEnergy>;
template class Energy<TanhMassEnergy<3>, 3>;
template class Potential<BarrierPotential, 1>;
template class Geometry<AttractorGeometry<7>, 7>;
template Spec<7> pullback(const Spec<3>&, const Eigen::MatrixBase<Mat<3, 7>>&, const Eigen::MatrixBase<Vec<3>>&);
template Spec<7> energize(const Spec<7>&, const Spec<7>&, const Vec<7>&, double, double*);
template Vec<6> energy_projector(const Mat<6, 6>&, const Vec<6>&, const Vec<6>&, double);
}  // namespace fabrics

TEST_CASE("explicit instantiations compile", "[core][instantiation]") {
  fabrics::Workspace<7> ws;
  ws.reset();
  CHECK(ws.M.isZero(0));
}
