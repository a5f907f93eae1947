/// \file
/// What a fabric component is: one small type that owns its parameters, fills its task states from
/// the tick's shared kinematics (TickKinematics: one forward-kinematics pass per control tick serves
/// every component) and contributes a geometry term and/or a forcing potential to the controller's
/// tree. The thesis's five are in attractors.hpp and repulsion.hpp (whose BarrierPairs is the
/// building block of any distance term); examples/custom_term/plane_barrier.hpp writes a sixth
/// outside the library.
///
/// A component `C` for DOF N has
/// \code
///   struct C {
///     struct Params { ... };                              // defaults; validated by the constructor
///     C(const RobotModel<N>& model, const Params& p);     // throws fabrics::Error on a bad value
///     void update(const TickKinematics<N>& tick);         // this tick's task states
///     auto geometry() const;  // and/or                   // pull(map, Term) and sums of them
///     auto forcing() const;                               // pull(map, Potential) and sums of them
///     // optional:
///     const PairBatch<N>& guard_pairs() const;            // distance pairs the clearance guard watches
///     void report(ComponentStats& stats) const;           // diagnostics of the tick
///     void reserve(const World& world);                   // grow buffers outside the control loop
///     static constexpr bool tick_only = true;             // update() reads only the tick and own members
///   };
/// \endcode
/// `tick_only` lets the controller reuse the energy check's evaluation (ControlParams::reuse_evaluation):
/// declare it only where update() reads nothing but the tick (kinematics, world) and the
/// component's own members, which change only between steps through the controller.
/// geometry() and forcing() return expressions that reference the component's own leaves (built
/// once, when the controller assembles its tree; a component never moves afterwards). check_component
/// states each requirement in a sentence at the user's line. Units: SI.
#pragma once

#include <fabrics/core/expressions.hpp>
#include <fabrics/core/pair_batch.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/world/world.hpp>

#include <limits>
#include <type_traits>

namespace fabrics {


/// The tick's shared kinematics: one forward-kinematics pass at (q, q̇) with every collision
/// sphere's centre, Jacobian, J̇q̇ and velocity, the links' bounding spheres and the world.
template <int N>
class TickKinematics {
 public:
  /// Buffers for \p model (referenced; must outlive this object).
  explicit TickKinematics(const RobotModel<N>& model) : kin(model), model_(&model), bounds_(model) {
    sphere_vel_.setZero(static_cast<Eigen::Index>(model.spheres.size()), 3);
    sphere_jp_.setZero(kPadded, 3 * static_cast<Eigen::Index>(model.spheres.size()));
    bounds_.world_centers(kin, link_center_world_);  // until the first update: the link frames' centres
  }

  /// The kinematics pass of the tick: link poses, sphere centres, Jacobians, J̇q̇ and velocities.
  void update(const Vec<N>& q, const Vec<N>& qd) {
    forward_kinematics(*model_, kin, q, qd);
    sphere_kinematics(*model_, kin);
    sphere_jdot_qdot(*model_, kin);
    for (int c = 0; c < 3; ++c) sphere_vel_.col(c).noalias() = kin.sphere_J[c] * qd;
    const int S = static_cast<int>(sphere_vel_.rows());
    double* out = sphere_jp_.data();  // by sphere: sphere s's ∂c/∂q along x, y, z are columns 3s, 3s + 1, 3s + 2
    for (int c = 0; c < 3; ++c) FABRICS_SIMD_CALL(by_sphere<N>, kin.sphere_J[c].data(), S, c, out);
    bounds_.world_centers(kin, link_center_world_);
  }
  /// Sets the world the repulsion components read (referenced; nullptr for none).
  void set_world(const World* world) { world_ = world; }

  /// The model.
  [[nodiscard]] const RobotModel<N>& model() const { return *model_; }
  /// The world (nullptr for none).
  [[nodiscard]] const World* world() const { return world_; }
  /// Joint position of the tick.
  [[nodiscard]] const Vec<N>& q() const { return kin.q; }
  /// Joint velocity of the tick.
  [[nodiscard]] const Vec<N>& qd() const { return kin.qd; }
  /// Centre of sphere \p s (base frame, m).
  [[nodiscard]] Eigen::Vector3d sphere_center(int s) const { return kin.sphere_centers.row(s).transpose(); }
  /// Velocity J_s q̇ of sphere \p s's centre (m/s).
  [[nodiscard]] Eigen::Vector3d sphere_velocity(int s) const { return sphere_vel_.row(s).transpose(); }
  /// Every sphere's centre velocity, one row per sphere (S × 3, column-major: each axis contiguous).
  [[nodiscard]] const Eigen::Matrix<double, Eigen::Dynamic, 3>& sphere_velocities() const { return sphere_vel_; }
  /// J̇_s q̇ of sphere \p s's centre (m/s²).
  [[nodiscard]] Eigen::Vector3d sphere_accel(int s) const { return kin.sphere_jdot_qdot.row(s).transpose(); }
  /// Sphere \p s's centre Jacobian by sphere: three contiguous columns ∂c_x/∂q, ∂c_y/∂q, ∂c_z/∂q of
  /// PairBatch<N>::padded entries each (the lanes from N on are 0), so a row nᵀJ_s is three packet
  /// loads and multiply-adds.
  [[nodiscard]] const double* sphere_jacobian_by_sphere(int s) const { return sphere_jp_.data() + 3 * kPadded * static_cast<Eigen::Index>(s); }
  /// nᵀ J_s of sphere \p s along (\p nx, \p ny, \p nz), padded (PairBatch<N>::PaddedRow; lanes N… are 0).
  [[nodiscard]] typename PairBatch<N>::PaddedRow project_padded(double nx, double ny, double nz, int s) const {
    return project_by_sphere(sphere_jacobian_by_sphere(s), nx, ny, nz);
  }
  /// nᵀ J along (\p nx, \p ny, \p nz) of a Jacobian \p J by sphere (sphere_jacobian_by_sphere's
  /// layout), padded: one row (the batches' loops fill many at once with internal::project_rows).
  [[nodiscard]] static typename PairBatch<N>::PaddedRow project_by_sphere(const double* J, double nx, double ny, double nz) {
    using Row = typename PairBatch<N>::PaddedRow;
    return nx * Eigen::Map<const Row>(J) + ny * Eigen::Map<const Row>(J + kPadded) + nz * Eigen::Map<const Row>(J + 2 * kPadded);
  }
  /// nᵀ J_s: the Jacobian of sphere \p s's centre along the unit vector \p n, written into \p row.
  template <class Row>
  void project(const Eigen::Vector3d& n, int s, Row&& row) const {
    row = project_padded(n.x(), n.y(), n.z(), s).template head<N>();
  }
  /// nᵀ (J_a − J_b): the Jacobian of the distance between spheres \p a and \p b along \p n, into \p row.
  template <class Row>
  void project(const Eigen::Vector3d& n, int a, int b, Row&& row) const {
    row = (project_padded(n.x(), n.y(), n.z(), a) - project_padded(n.x(), n.y(), n.z(), b)).template head<N>();
  }
  /// Centre of link \p k's bounding sphere at the tick (base frame; k = −1 is the base).
  [[nodiscard]] const Eigen::Vector3d& link_center(int k) const { return link_center_world_[k + 1]; }
  /// Radius of link \p k's bounding sphere (m); negative for a link without spheres.
  [[nodiscard]] double link_radius(int k) const { return bounds_.radius[static_cast<size_t>(k + 1)]; }

  KinematicsData<N> kin;  ///< the pass itself (frames, sphere centres, sphere Jacobians)

 private:
  const RobotModel<N>* model_;
  const World* world_ = nullptr;
  LinkBounds<N> bounds_;                                  // link bounding spheres (link frames)
  std::array<Eigen::Vector3d, N + 1> link_center_world_;  // their centres this tick, base frame
  static constexpr int kPadded = PairBatch<N>::padded;
  Eigen::Matrix<double, Eigen::Dynamic, 3> sphere_vel_;
  Eigen::Matrix<double, kPadded, Eigen::Dynamic> sphere_jp_;  // sphere_jacobian_by_sphere
};

/// What the repulsion components saw in a tick (the controller's diagnostics).
struct ComponentStats {
  int obstacle_pairs = 0;  ///< sphere–obstacle pairs within activation and approaching
  int self_pairs = 0;      ///< self sphere pairs within activation and approaching
  int limit_barriers = 0;  ///< joint-limit barriers within activation and approaching
  double min_clearance = std::numeric_limits<double>::infinity();       ///< min sphere–obstacle distance seen (m)
  double min_self_clearance = std::numeric_limits<double>::infinity();  ///< min self pair distance seen (m)
};

/// A geometry expression that adds nothing (the sum's neutral element).
struct NoGeometry : GeometryExpr<NoGeometry> {
  /// Adds nothing.
  template <class Ctx, int N>
  void accumulate(const Ctx& /*ctx*/, Workspace<N>& /*ws*/) const {}
};
/// A potential expression that adds nothing.
struct NoPotential : PotentialExpr<NoPotential> {
  /// Adds nothing.
  template <class Ctx, int N>
  void accumulate(const Ctx& /*ctx*/, Workspace<N>& /*ws*/) const {}
};

namespace internal {
template <class C, class = void>
struct has_params : std::false_type {};
template <class C>
struct has_params<C, std::void_t<typename C::Params>> : std::is_default_constructible<typename C::Params> {};
template <class C, int N, class = void>
struct has_update : std::false_type {};
template <class C, int N>
struct has_update<C, N, std::void_t<decltype(std::declval<C&>().update(std::declval<const TickKinematics<N>&>()))>>
    : std::true_type {};
template <class C, class = void>
struct has_geometry : std::false_type {};
template <class C>
struct has_geometry<C, std::void_t<decltype(std::declval<const C&>().geometry())>> : std::true_type {};
template <class C, class = void>
struct has_forcing : std::false_type {};
template <class C>
struct has_forcing<C, std::void_t<decltype(std::declval<const C&>().forcing())>> : std::true_type {};
template <class C, int N, class = void>
struct has_guard_pairs : std::false_type {};
template <class C, int N>
struct has_guard_pairs<C, N, std::void_t<decltype(std::declval<const C&>().guard_pairs())>>
    : std::is_convertible<decltype(std::declval<const C&>().guard_pairs()), const PairBatch<N>&> {};
template <class C, class = void>
struct has_report : std::false_type {};
template <class C>
struct has_report<C, std::void_t<decltype(std::declval<const C&>().report(std::declval<ComponentStats&>()))>> : std::true_type {};
template <class C, class = void>
struct is_tick_only : std::false_type {};
template <class C>
struct is_tick_only<C, std::enable_if_t<C::tick_only>> : std::true_type {};
template <class C, class = void>
struct has_reserve : std::false_type {};
template <class C>
struct has_reserve<C, std::void_t<decltype(std::declval<C&>().reserve(std::declval<const World&>()))>> : std::true_type {};
template <class C, class = void>
struct geometry_ok : std::true_type {};
template <class C>
struct geometry_ok<C, std::enable_if_t<has_geometry<C>::value>>
    : std::is_base_of<GeometryExpr<std::decay_t<decltype(std::declval<const C&>().geometry())>>,
                      std::decay_t<decltype(std::declval<const C&>().geometry())>> {};
template <class C, class = void>
struct forcing_ok : std::true_type {};
template <class C>
struct forcing_ok<C, std::enable_if_t<has_forcing<C>::value>>
    : std::is_base_of<PotentialExpr<std::decay_t<decltype(std::declval<const C&>().forcing())>>,
                      std::decay_t<decltype(std::declval<const C&>().forcing())>> {};
}  // namespace internal

/// Checks that \p C is a fabric component for DOF \p N (see the file comment); each unmet
/// requirement is a static_assert naming it. The controller calls it for every component.
template <class C, int N>
constexpr bool check_component() {
  static_assert(internal::has_params<C>::value,
                "fabrics component: the type must declare `struct Params` (or `using Params = ...;`), default-constructible, "
                "holding its parameters with their defaults");
  if constexpr (internal::has_params<C>::value) {
    static_assert(std::is_constructible<C, const RobotModel<N>&, const typename C::Params&>::value,
                  "fabrics component: the type must be constructible from (const RobotModel<N>& model, const Params& params)");
  }
  static_assert(internal::has_update<C, N>::value,
                "fabrics component: the type needs `void update(const TickKinematics<N>& tick)`, which fills its task states "
                "from the tick's shared kinematics");
  static_assert(internal::has_geometry<C>::value || internal::has_forcing<C>::value,
                "fabrics component: the type contributes nothing; give it `auto geometry() const` (pull(map, Term) and sums) "
                "and/or `auto forcing() const` (pull(map, Potential) and sums)");
  static_assert(internal::geometry_ok<C>::value,
                "fabrics component: geometry() must return a geometry expression: pull(map, Term), a sum of them, or NoGeometry{}");
  static_assert(internal::forcing_ok<C>::value,
                "fabrics component: forcing() must return a potential expression: pull(map, Potential), a sum of them, or "
                "NoPotential{}");
  return true;
}

namespace internal {
/// The component's geometry expression, or NoGeometry.
template <class C>
auto geometry_of(const C& c) {
  if constexpr (has_geometry<C>::value) {
    return c.geometry();
  } else {
    return NoGeometry{};
  }
}
/// The component's forcing expression, or NoPotential.
template <class C>
auto forcing_of(const C& c) {
  if constexpr (has_forcing<C>::value) {
    return c.forcing();
  } else {
    return NoPotential{};
  }
}
}  // namespace internal

}  // namespace fabrics
