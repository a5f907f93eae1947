/// \file
/// Expression templates of the spec algebra (DESIGN.md "Transform tree, energize once").
///
/// Building blocks:
/// - a *task map* gives, for an evaluation context (at least members `q`, `qd` of type Vec<N>),
///   x = φ(q), ẋ = Jq̇, J and J̇q̇ in a TaskState<D, N>;
/// - a *batch map* (derive from BatchMapTag) gives a runtime number of such states of one type
///   (obstacles × spheres): the whole batch is one node;
/// - a Term pairs a geometry generator h₂ with a Finsler energy Lₑ in the map's space.
///
/// The expression
/// \code
///   auto fabric = damp(force(energize(pull(ee_map, ee_term) + pull(q_map, q_term)
///                                     + pull(barriers, barrier_term)),
///                            pull(ee_map, ee_potential)),
///                      10.0);
///   const Workspace<7>& ws = fabric.evaluate(JointState<7>{q, qd}, workspace);
/// \endcode
/// is a compile-time tree; evaluating it accumulates Mₑ = ΣJᵀMₑ,ᵢJ, fₑ = ΣJᵀ(fₑ,ᵢ + Mₑ,ᵢJ̇q̇),
/// g = ΣJᵀMₑ,ᵢ(h₂,ᵢ + J̇q̇), ψ, ∂_qψ and Bq̇ straight into the joint-space Workspace, energizes once,
/// and never allocates (fixed-size Eigen only; a batch map owns its runtime storage).
///
/// **Lifetime / `auto` pitfall.** Like Eigen, `auto e = energize(...)` holds an *expression*, not a
/// result. Leaves (maps, terms, potentials) passed as lvalues are stored by const reference, so
/// they must outlive the expression (and changes to them, e.g. a new target, are seen by the next
/// evaluation, which is how a controller builds its tree once); leaves passed as temporaries are
/// stored by value; sub-expressions are always stored by value. Call `eval()` to get a concrete Spec.
/// Units: SI.
#pragma once

#include <fabrics/core/energies.hpp>
#include <fabrics/core/geometries.hpp>
#include <fabrics/core/potentials.hpp>
#include <fabrics/core/spec.hpp>

#include <type_traits>
#include <utility>

namespace fabrics {

/// What a task map reports at one configuration: x = φ(q), ẋ = Jq̇, J = ∂φ/∂q and J̇q̇.
template <int D, int N>
struct TaskState {
  Vec<D> x;          ///< Task-space position.
  Vec<D> xd;         ///< Task-space velocity Jq̇.
  Mat<D, N> J;       ///< Jacobian ∂φ/∂q.
  Vec<D> Jdot_qdot;  ///< Curvature term J̇q̇, so that ẍ = Jq̈ + J̇q̇.
};

/// The plainest evaluation context: joint position and velocity.
template <int N>
struct JointState {
  Vec<N> q;   ///< Joint position (rad or m).
  Vec<N> qd;  ///< Joint velocity (rad/s or m/s).
};

/// Joint-space storage a fabric expression evaluates into: every channel of thesis eq. 2.54 and
/// 2.60, and the result M q̈ + f = 0. Preallocated by the caller; evaluation never allocates.
template <int N>
struct Workspace {
  Mat<N, N> M;       ///< Mₑ = Σ Jᵢᵀ Mₑ,ᵢ Jᵢ.
  Vec<N> f_e;        ///< fₑ = Σ Jᵢᵀ (fₑ,ᵢ + Mₑ,ᵢ J̇ᵢq̇).
  Vec<N> g;          ///< g = Σ Jᵢᵀ Mₑ,ᵢ (h₂,ᵢ + J̇ᵢq̇).
  double L = 0.0;    ///< Lₑ = Σ Lₑ,ᵢ (the conserved energy Hₑ of the unforced fabric).
  Vec<N> f_fabric;   ///< Energized force fₑ + Pₑ[g − fₑ] = g + α Mₑq̇.
  double alpha = 0;  ///< Energization coefficient α (0 when the projector term was dropped).
  double psi = 0.0;  ///< Σ ψᵢ of the forcing potentials.
  Vec<N> dpsi;       ///< ∂_qψ = Σ Jᵢᵀ ∂ₓψᵢ.
  Vec<N> damping;    ///< B q̇.
  Vec<N> f;          ///< Total force: f_fabric + ∂_qψ + Bq̇ (natural form Mₑq̈ + f = 0).

  /// Zeroes every channel.
  void reset() {
    M.setZero();
    f_e.setZero();
    g.setZero();
    f_fabric.setZero();
    dpsi.setZero();
    damping.setZero();
    f.setZero();
    L = alpha = psi = 0.0;
  }
  /// The fabric as a natural-form spec (Mₑ, f).
  [[nodiscard]] Spec<N> spec() const { return Spec<N>{M, f}; }
  /// Its acceleration q̈ = −Mₑ⁺ f.
  [[nodiscard]] Vec<N> acceleration() const { return -pinv_solve<N>(M, f); }
};

/// Marker base of batch maps: types with `int size() const` and
/// `template <class Ctx, int N> void evaluate(const Ctx&, int k, TaskState<dim, N>&) const`.
struct BatchMapTag {};

/// Marker base of Term (geometry + energy pairs).
struct TermTag {};

/// A fabric component's pair in one task space: geometry generator h₂ and Finsler energy Lₑ.
template <class G, class E>
class Term : public TermTag {
  static_assert(G::dim == E::dim, "Term: geometry and energy must live in the same space");

 public:
  /// Dimension of the task space.
  static constexpr int dim = G::dim;
  /// Pairs \p geometry with \p energy (both copied).
  Term(const G& geometry, const E& energy) : geometry_(geometry), energy_(energy) {}
  /// The geometry.
  G& geometry() { return geometry_; }
  /// The geometry.
  const G& geometry() const { return geometry_; }
  /// The energy.
  E& energy() { return energy_; }
  /// The energy.
  const E& energy() const { return energy_; }

 private:
  G geometry_;
  E energy_;
};

/// The identity map of an N-dimensional joint space: x = q, J = I, J̇q̇ = 0.
template <int N>
struct IdentityMap {
  /// Dimension of the task space (= N).
  static constexpr int dim = N;
  /// Fills \p out from ctx.q, ctx.qd.
  template <class Ctx>
  void evaluate(const Ctx& ctx, TaskState<N, N>& out) const {
    out.x = ctx.q;
    out.xd = ctx.qd;
    out.J.setIdentity();
    out.Jdot_qdot.setZero();
  }
};

namespace internal {
/// DOF of an evaluation context (the compile-time size of ctx.q).
template <class Ctx>
inline constexpr int ctx_dof = std::decay_t<decltype(std::declval<const Ctx&>().q)>::RowsAtCompileTime;
/// Storage of a leaf: const reference for an lvalue, value for an rvalue.
template <class T>
using stored_t = std::conditional_t<std::is_lvalue_reference<T>::value, const std::remove_reference_t<T>&,
                                    std::decay_t<T>>;
template <class T>
inline constexpr bool is_batch_map = std::is_base_of<BatchMapTag, std::decay_t<T>>::value;
template <class T>
inline constexpr bool is_term = std::is_base_of<TermTag, std::decay_t<T>>::value;
template <class T, class = void>
struct is_potential_impl : std::false_type {};
template <class T>
struct is_potential_impl<T, std::void_t<decltype(T::dim)>>
    : std::is_base_of<Potential<T, T::dim>, T> {};
template <class T>
inline constexpr bool is_potential = is_potential_impl<std::decay_t<T>>::value;
/// Customisation point: a specialisation with `value = true` and a static `make<MapS, LeafS>(map,
/// leaf)` gives pull(map, leaf) a node of its own (core/pair_batch.hpp: barriers over a PairBatch).
template <class Map, class Leaf, class = void>
struct batched_pull : std::false_type {};

/// Adds one pulled term to the workspace (thesis eq. 2.54).
template <class TermT, int D, int N>
inline void add_term(const TermT& term, const TaskState<D, N>& ts, Workspace<N>& ws) {
  EnergyEval<D> ee;
  term.energy().evaluate(ts.x, ts.xd, ee);
  if (ee.L == 0.0 && ee.M.isZero(0.0) && ee.f.isZero(0.0)) return;  // e.g. a barrier moving away
  const Vec<D> h = term.geometry().h2(ts.x, ts.xd);
  const Mat<D, N> MJ = ee.M * ts.J;
  ws.M.noalias() += ts.J.transpose() * MJ;
  const Vec<D> Mc = ee.M * ts.Jdot_qdot;
  const Vec<D> fe = ee.f + Mc;
  const Vec<D> g = ee.M * h + Mc;
  ws.f_e.noalias() += ts.J.transpose() * fe;
  ws.g.noalias() += ts.J.transpose() * g;
  ws.L += ee.L;
}

/// Adds one pulled potential to the workspace.
template <class PotT, int D, int N>
inline void add_potential(const PotT& pot, const TaskState<D, N>& ts, Workspace<N>& ws) {
  double psi;
  Vec<D> grad;
  pot.evaluate(ts.x, psi, grad);
  ws.psi += psi;
  ws.dpsi.noalias() += ts.J.transpose() * grad;
}
}  // namespace internal

/// CRTP base of geometry-level expressions (pulled terms and their sums).
template <class Derived>
class GeometryExpr {
 public:
  /// The derived node.
  const Derived& derived() const { return static_cast<const Derived&>(*this); }
  /// Combined geometry in Q written with the energy metric, (Mₑ, g).
  template <class Ctx, int N = internal::ctx_dof<Ctx>>
  [[nodiscard]] Spec<N> eval(const Ctx& ctx) const {
    Workspace<N> ws;
    ws.reset();
    derived().accumulate(ctx, ws);
    return Spec<N>{ws.M, ws.g};
  }
};

/// CRTP base of potential-level expressions (pulled potentials and their sums).
template <class Derived>
class PotentialExpr {
 public:
  /// The derived node.
  const Derived& derived() const { return static_cast<const Derived&>(*this); }
  /// ψ(q) of the whole expression.
  template <class Ctx, int N = internal::ctx_dof<Ctx>>
  [[nodiscard]] double eval(const Ctx& ctx) const {
    Workspace<N> ws;
    ws.reset();
    derived().accumulate(ctx, ws);
    return ws.psi;
  }
};

/// CRTP base of fabric-level expressions (energized, forced, damped).
template <class Derived>
class FabricExpr {
 public:
  /// The derived node.
  const Derived& derived() const { return static_cast<const Derived&>(*this); }
  /// Evaluates the fabric at \p ctx into \p ws (reset first) and returns it. Does not allocate.
  template <class Ctx, int N = internal::ctx_dof<Ctx>>
  const Workspace<N>& evaluate(const Ctx& ctx, Workspace<N>& ws) const {
    ws.reset();
    derived().accumulate(ctx, ws);
    ws.f = ws.f_fabric + ws.dpsi + ws.damping;
    return ws;
  }
  /// The fabric as a concrete natural-form spec (Mₑ, f): Mₑq̈ + f = 0.
  template <class Ctx, int N = internal::ctx_dof<Ctx>>
  [[nodiscard]] Spec<N> eval(const Ctx& ctx) const {
    Workspace<N> ws;
    return evaluate(ctx, ws).spec();
  }
};

/// pull(map, term): one term pulled back through one map.
template <class MapS, class TermS>
class PullTermExpr : public GeometryExpr<PullTermExpr<MapS, TermS>> {
 public:
  /// Stores the leaves (see the lifetime note at the top of this file).
  template <class A, class B>
  PullTermExpr(A&& map, B&& term) : map_(std::forward<A>(map)), term_(std::forward<B>(term)) {}
  /// Adds the term to \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    constexpr int D = std::decay_t<MapS>::dim;
    static_assert(D == std::decay_t<TermS>::dim, "pull: map and term dimensions differ");
    TaskState<D, N> ts;
    map_.evaluate(ctx, ts);
    internal::add_term(term_, ts, ws);
  }

 private:
  MapS map_;
  TermS term_;
};

/// pull(batch, term): one term pulled back through every map of a runtime-sized batch.
template <class MapS, class TermS>
class PullEachTermExpr : public GeometryExpr<PullEachTermExpr<MapS, TermS>> {
 public:
  /// Stores the leaves (see the lifetime note at the top of this file).
  template <class A, class B>
  PullEachTermExpr(A&& map, B&& term) : map_(std::forward<A>(map)), term_(std::forward<B>(term)) {}
  /// Adds every element's term to \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    constexpr int D = std::decay_t<MapS>::dim;
    static_assert(D == std::decay_t<TermS>::dim, "pull: map and term dimensions differ");
    TaskState<D, N> ts;
    const int n = map_.size();
    for (int k = 0; k < n; ++k) {
      map_.evaluate(ctx, k, ts);
      internal::add_term(term_, ts, ws);
    }
  }

 private:
  MapS map_;
  TermS term_;
};

/// pull(map, potential): a potential pulled back through one map, ψ(φ(q)), ∂_qψ = Jᵀ∂ₓψ.
template <class MapS, class PotS>
class PullPotentialExpr : public PotentialExpr<PullPotentialExpr<MapS, PotS>> {
 public:
  /// Stores the leaves (see the lifetime note at the top of this file).
  template <class A, class B>
  PullPotentialExpr(A&& map, B&& pot) : map_(std::forward<A>(map)), pot_(std::forward<B>(pot)) {}
  /// Adds ψ and ∂_qψ to \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    constexpr int D = std::decay_t<MapS>::dim;
    static_assert(D == std::decay_t<PotS>::dim, "pull: map and potential dimensions differ");
    TaskState<D, N> ts;
    map_.evaluate(ctx, ts);
    internal::add_potential(pot_, ts, ws);
  }

 private:
  MapS map_;
  PotS pot_;
};

/// pull(batch, potential): a potential pulled back through every map of a batch.
template <class MapS, class PotS>
class PullEachPotentialExpr : public PotentialExpr<PullEachPotentialExpr<MapS, PotS>> {
 public:
  /// Stores the leaves (see the lifetime note at the top of this file).
  template <class A, class B>
  PullEachPotentialExpr(A&& map, B&& pot) : map_(std::forward<A>(map)), pot_(std::forward<B>(pot)) {}
  /// Adds every element's ψ and ∂_qψ to \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    constexpr int D = std::decay_t<MapS>::dim;
    static_assert(D == std::decay_t<PotS>::dim, "pull: map and potential dimensions differ");
    TaskState<D, N> ts;
    const int n = map_.size();
    for (int k = 0; k < n; ++k) {
      map_.evaluate(ctx, k, ts);
      internal::add_potential(pot_, ts, ws);
    }
  }

 private:
  MapS map_;
  PotS pot_;
};

/// a + b of two geometry expressions (combination).
template <class A, class B>
class SumGeometryExpr : public GeometryExpr<SumGeometryExpr<A, B>> {
 public:
  /// Stores both sub-expressions by value.
  SumGeometryExpr(const A& a, const B& b) : a_(a), b_(b) {}
  /// Adds both to \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    a_.accumulate(ctx, ws);
    b_.accumulate(ctx, ws);
  }

 private:
  A a_;
  B b_;
};

/// a + b of two potential expressions.
template <class A, class B>
class SumPotentialExpr : public PotentialExpr<SumPotentialExpr<A, B>> {
 public:
  /// Stores both sub-expressions by value.
  SumPotentialExpr(const A& a, const B& b) : a_(a), b_(b) {}
  /// Adds both to \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    a_.accumulate(ctx, ws);
    b_.accumulate(ctx, ws);
  }

 private:
  A a_;
  B b_;
};

/// energize(expr): energizes the combined geometry once with the combined energy
/// (thesis eq. 2.54): f_fabric = fₑ + Pₑ[g − fₑ] = g + αMₑq̇, α = −(q̇ᵀMₑq̇)⁻¹q̇ᵀ(g − fₑ).
/// For q̇ᵀMₑq̇ ≤ min_kinetic the projector term is 0 (f_fabric = fₑ, α = 0; see kMinEnergizeKinetic).
template <class G>
class EnergizedExpr : public FabricExpr<EnergizedExpr<G>> {
 public:
  /// Stores the geometry expression by value.
  EnergizedExpr(const G& g, double min_kinetic) : g_(g), min_kinetic_(min_kinetic) {}
  /// Accumulates the geometry and energizes it in \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    g_.accumulate(ctx, ws);
    const Vec<N> Mqd = ws.M * ctx.qd;
    const double kinetic = ctx.qd.dot(Mqd);
    if (kinetic > min_kinetic_) {
      ws.alpha = -ctx.qd.dot(ws.g - ws.f_e) / kinetic;
      ws.f_fabric = ws.g + ws.alpha * Mqd;
    } else {
      ws.alpha = 0.0;
      ws.f_fabric = ws.f_e;
    }
  }

 private:
  G g_;
  double min_kinetic_;
};

/// force(fabric, potential): Mₑq̈ + f_fabric = −∂_qψ.
template <class F, class P>
class ForcedExpr : public FabricExpr<ForcedExpr<F, P>> {
 public:
  /// Stores both sub-expressions by value.
  ForcedExpr(const F& f, const P& p) : f_(f), p_(p) {}
  /// Accumulates the fabric and the potential.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    f_.accumulate(ctx, ws);
    p_.accumulate(ctx, ws);
  }

 private:
  F f_;
  P p_;
};

/// Damping proportional to the fabric's own metric: B = b I + β Mₑ (b > 0, β ≥ 0). B is positive
/// definite, so Hₑ + ψ still decreases (dH/dt = −q̇ᵀBq̇); the β part damps every task in its own
/// metric, so an overdamped fabric descends its potential along −(βMₑ)⁻¹∂ψ, a well-conditioned
/// (Gauss–Newton-like) direction, instead of the plain gradient.
struct MetricDamping {
  double b = 1.0;     ///< isotropic part (N·m·s/rad)
  double beta = 0.0;  ///< multiple of Mₑ (1/s)
};

/// damp(fabric, B): adds B q̇ with a scalar B = b I (b > 0), a symmetric positive definite matrix,
/// or MetricDamping (B = b I + β Mₑ).
template <class F, class BType>
class DampedExpr : public FabricExpr<DampedExpr<F, BType>> {
 public:
  /// Stores the fabric by value and B.
  DampedExpr(const F& f, const BType& B) : f_(f), B_(B) {}
  /// Accumulates the fabric and adds Bq̇.
  template <class Ctx, int N>
  void accumulate(const Ctx& ctx, Workspace<N>& ws) const {
    f_.accumulate(ctx, ws);
    if constexpr (std::is_arithmetic<BType>::value) {
      ws.damping += B_ * ctx.qd;
    } else if constexpr (std::is_same<BType, MetricDamping>::value) {
      ws.damping += B_.b * ctx.qd;
      ws.damping.noalias() += B_.beta * (ws.M * ctx.qd);
    } else {
      ws.damping.noalias() += B_ * ctx.qd;
    }
  }

 private:
  F f_;
  BType B_;
};

/// Pulls a term or a potential back through a map or a batch of maps (see the file comment).
template <class Map, class T>
[[nodiscard]] auto pull(Map&& map, T&& leaf) {
  using MapS = internal::stored_t<Map&&>;
  using LeafS = internal::stored_t<T&&>;
  if constexpr (internal::batched_pull<std::decay_t<Map>, std::decay_t<T>>::value) {
    return internal::batched_pull<std::decay_t<Map>, std::decay_t<T>>::template make<MapS, LeafS>(std::forward<Map>(map),
                                                                                               std::forward<T>(leaf));
  } else if constexpr (internal::is_term<T>) {
    if constexpr (internal::is_batch_map<Map>) {
      return PullEachTermExpr<MapS, LeafS>(std::forward<Map>(map), std::forward<T>(leaf));
    } else {
      return PullTermExpr<MapS, LeafS>(std::forward<Map>(map), std::forward<T>(leaf));
    }
  } else {
    static_assert(internal::is_potential<T>, "pull: the second argument must be a Term or a Potential");
    if constexpr (internal::is_batch_map<Map>) {
      return PullEachPotentialExpr<MapS, LeafS>(std::forward<Map>(map), std::forward<T>(leaf));
    } else {
      return PullPotentialExpr<MapS, LeafS>(std::forward<Map>(map), std::forward<T>(leaf));
    }
  }
}

/// Combination of two geometry expressions.
template <class A, class B>
[[nodiscard]] SumGeometryExpr<A, B> operator+(const GeometryExpr<A>& a, const GeometryExpr<B>& b) {
  return SumGeometryExpr<A, B>(a.derived(), b.derived());
}

/// Sum of two potential expressions.
template <class A, class B>
[[nodiscard]] SumPotentialExpr<A, B> operator+(const PotentialExpr<A>& a, const PotentialExpr<B>& b) {
  return SumPotentialExpr<A, B>(a.derived(), b.derived());
}

/// Energizes a geometry expression once with its combined energy.
template <class G>
[[nodiscard]] EnergizedExpr<G> energize(const GeometryExpr<G>& g, double min_kinetic = kMinEnergizeKinetic) {
  return EnergizedExpr<G>(g.derived(), min_kinetic);
}

/// Forces a fabric with a potential expression.
template <class F, class P>
[[nodiscard]] ForcedExpr<F, P> force(const FabricExpr<F>& f, const PotentialExpr<P>& p) {
  return ForcedExpr<F, P>(f.derived(), p.derived());
}

/// Forces a fabric with a joint-space potential (dimension = DOF), taken through the identity map.
template <class F, class P, std::enable_if_t<internal::is_potential<P>, int> = 0>
[[nodiscard]] auto force(const FabricExpr<F>& f, P&& potential) {
  return force(f, pull(IdentityMap<std::decay_t<P>::dim>{}, std::forward<P>(potential)));
}

/// Damps a fabric with B = b I. \throws Error unless b > 0 and finite.
template <class F>
[[nodiscard]] DampedExpr<F, double> damp(const FabricExpr<F>& f, double b) {
  if (!(b > 0 && std::isfinite(b))) throw Error("damp: damping gain must be positive, got " + std::to_string(b));
  return DampedExpr<F, double>(f.derived(), b);
}

/// Damps a fabric with B = b I + β Mₑ. \throws Error unless b > 0 and β ≥ 0 (finite).
template <class F>
[[nodiscard]] DampedExpr<F, MetricDamping> damp(const FabricExpr<F>& f, const MetricDamping& B) {
  if (!(B.b > 0 && std::isfinite(B.b)) || !(B.beta >= 0 && std::isfinite(B.beta)))
    throw Error("damp: MetricDamping needs b > 0 and beta >= 0");
  return DampedExpr<F, MetricDamping>(f.derived(), B);
}

/// Damps a fabric with a matrix B. \throws Error unless B is symmetric positive definite.
template <class F, int N>
[[nodiscard]] DampedExpr<F, Mat<N, N>> damp(const FabricExpr<F>& f, const Mat<N, N>& B) {
  if (!B.allFinite() || !B.isApprox(B.transpose(), 1e-12) || B.llt().info() != Eigen::Success)
    throw Error("damp: damping matrix B must be symmetric positive definite");
  return DampedExpr<F, Mat<N, N>>(f.derived(), B);
}

}  // namespace fabrics
