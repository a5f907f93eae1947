/// \file
/// The fabric controller as a composition of components (components/component.hpp).
///
/// ComposedController<N, Components...> runs one control tick: one kinematics pass shared by every
/// component, each component's task states, the tree damp(force(energize(Σ geometry), Σ forcing), B)
/// built once over the components (one expression, no allocation), the (Mₑ + αI) acceleration rule,
/// the per-joint box with braking room and the clearance guard (control/limits.hpp, control/guard.hpp),
/// then the explicit second-order step of thesis eq. 3.13–3.14.
///
/// FabricController<N, Extra...> is the thesis's default composition (section 3.3: end-effector
/// attractor on three points, joint-space attractor, repulsion from obstacles, self-collision and
/// joint limits) with its goal and posture API; `Extra...` are the user's own components, added to
/// the default set:
/// \code
///   FabricController<7, UprightTool> fabric(panda, FabricParams{}, UprightTool::Params{});
/// \endcode
/// Frames: robot base. Units: SI.
#pragma once

#include <fabrics/components/components.hpp>
#include <fabrics/control/guard.hpp>
#include <fabrics/control/limits.hpp>
#include <fabrics/core/core.hpp>
#include <fabrics/robot/ik.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/world/clearance.hpp>
#include <fabrics/world/world.hpp>

#include <Eigen/Cholesky>

#include <cstring>
#include <memory>
#include <tuple>
#include <utility>
#include <vector>

namespace fabrics {

/// Joint state of the fabric (the behavioural dynamics the robot tracks).
template <int N>
struct FabricState {
  Vec<N> q = Vec<N>::Zero();    ///< position (rad or m)
  Vec<N> qd = Vec<N>::Zero();   ///< velocity
  Vec<N> qdd = Vec<N>::Zero();  ///< acceleration of the last step
};

/// What the controller adds to its components: damping, limits and the clearance guard.
struct ControlParams {
  /// Joint-space damping b in B = b I + β Mₑ (N·m·s/rad). The explicit step is stable while the
  /// damping exceeds about ½·stiffness·Δt in every joint direction.
  double damping = 1.0;
  /// Metric-proportional damping β (1/s): damps each task in its own metric, so the arm descends the
  /// attractor along a well-conditioned (Gauss–Newton-like) direction instead of creeping down a
  /// narrow valley of the plain gradient.
  double metric_damping = 5.0;
  /// Fraction of the model's velocity limits the fabric may use (1 = the full limits).
  double velocity_scale = 0.9;
  /// Acceleration/jerk limiting with (Mₑ + αI) (thesis 3.3.4).
  bool limit_acceleration = true;
  /// Keep the integrated state inside the position and velocity limits (per-joint box with braking
  /// room). Off only to study the raw fabric (e.g. its stability theorem).
  bool enforce_state_limits = true;
  /// The clearance guard: every pair near contact keeps room to stop guard.margin clear. The barrier
  /// metric alone lets a slow, steady forcing creep into an obstacle (its metric is floored near
  /// contact). Runs only with enforce_state_limits.
  GuardParams guard;
  /// The energy-checked step (README "Guarantees": Stability): after the
  /// explicit step, Hₑ + ψ is evaluated at the next state, and a step that would raise it by more
  /// than energy_tolerance·(1 + |Hₑ + ψ|) is corrected. The raw fabric (limit_acceleration and
  /// enforce_state_limits off) splits the tick in halves, up to max_energy_halvings times, scales
  /// the velocity down where that suffices, and as a last resort stops where it is: Hₑ + ψ never
  /// rises. With the limits on, a step the limiter, the state box or the guard changed is theirs and
  /// is not checked (the second line comes first); the fabric's own step is, and its velocity is
  /// scaled down as far as the acceleration box allows. Costs one more fabric evaluation per
  /// checked tick, more while it splits.
  bool energy_check = true;
  /// Relative tolerance of the energy check (1e-9: well above the rounding of Hₑ + ψ).
  double energy_tolerance = 1e-9;
  /// How often the raw fabric's tick may be halved (4: at most 16 sub-steps of Δt/16).
  int max_energy_halvings = 4;
  /// First same as last: the energy check evaluates the fabric at the state it returns, so when the
  /// next step() is given exactly that state (bit for bit, as in a loop that feeds the fabric its
  /// own state) and nothing else the fabric reads has changed, that evaluation is the next step's
  /// and is not repeated. The world's obstacles are compared with a copy taken at the evaluation;
  /// the goal, posture, world and components change only through the controller (set_goal…,
  /// set_world, the non-const component<C>(), each of which drops the evaluation). The results are
  /// the same bit for bit with it off; it applies only when every component declares `static
  /// constexpr bool tick_only = true` (its update() reads nothing but the tick and its own
  /// members; the built-in components do).
  bool reuse_evaluation = true;

  /// \throws Error naming the field that is out of range.
  void validate() const {
    if (!(energy_tolerance >= 0 && std::isfinite(energy_tolerance))) throw Error("ControlParams::energy_tolerance must be >= 0");
    if (!(max_energy_halvings >= 0 && max_energy_halvings <= 20))
      throw Error("ControlParams::max_energy_halvings must be in [0, 20]");
    if (!(damping > 0 && std::isfinite(damping))) throw Error("ControlParams::damping must be positive");
    if (!(metric_damping >= 0 && std::isfinite(metric_damping))) throw Error("ControlParams::metric_damping must be >= 0");
    if (!(velocity_scale > 0 && velocity_scale <= 1)) throw Error("ControlParams::velocity_scale must be in (0, 1]");
    guard.validate();
  }
};

/// Per-step diagnostics.
struct FabricDiagnostics {
  double energy = 0.0;          ///< Lₑ of the combined fabric
  double potential = 0.0;       ///< ψ of the forcing terms
  double alpha_energize = 0.0;  ///< energization coefficient
  double alpha_limit = 0.0;     ///< α of the (Mₑ + αI) limiter (0 when not limiting)
  int clamped_joints = 0;       ///< joints whose acceleration the position/velocity box clamped
  int guarded_pairs = 0;        ///< pairs whose acceleration the clearance guard corrected
  /// Hₑ + ψ at the returned state as the energy check evaluated it (an upper bound after a stop;
  /// NaN without the check, on a tick whose step the limiter, box or guard changed, or where the
  /// next state's fabric is not finite).
  double energy_next = 0.0;
  int energy_evaluations = 0;   ///< fabric evaluations the energy check took this tick
  int energy_substeps = 1;      ///< sub-steps the tick was split into (raw fabric)
  bool reused_evaluation = false; ///< the step's own evaluation was the previous check's (ControlParams::reuse_evaluation)
  bool energy_projected = false;  ///< the check scaled the velocity down
  bool energy_stopped = false;    ///< the check's last resort: the arm stopped where it was
  ComponentStats components;    ///< active barriers and minimum clearances
};

namespace internal {
/// One component in the controller's storage (constructed in place, never moved).
template <std::size_t I, class C>
struct Slot {
  template <int N>
  Slot(const RobotModel<N>& model, const typename C::Params& p) : value(model, p) {}
  C value;
};
template <int N, class Seq, class... Cs>
struct Slots;
template <int N, std::size_t... I, class... Cs>
struct Slots<N, std::index_sequence<I...>, Cs...> : Slot<I, Cs>... {
  explicit Slots(const RobotModel<N>& model, const typename Cs::Params&... p) : Slot<I, Cs>(model, p)... {}
};
/// Index of the first \p C in \p Cs.
template <class C, class... Cs>
constexpr std::size_t index_of() {
  constexpr bool same[] = {std::is_same<C, Cs>::value..., false};
  for (std::size_t i = 0; i < sizeof...(Cs); ++i)
    if (same[i]) return i;
  return sizeof...(Cs);
}
/// \p p after p.validate() (a model, ControlParams, FabricParams): lets constructors check first.
template <class P>
const P& validated(const P& p) {
  p.validate();
  return p;
}
}  // namespace internal

/// A fabric controller over the compile-time list \p Components (each checked by check_component).
/// Build it once, then call step() every control tick: it never allocates there (for worlds no
/// larger than at the last set_world). Copying is disabled (the model is referenced and must
/// outlive the controller); moving is cheap.
template <int N, class... Components>
class ComposedController {
  static_assert(sizeof...(Components) > 0, "ComposedController: give at least one component");
  static_assert((check_component<Components, N>() && ...), "ComposedController: a component does not fit the concept");

 public:
  /// Controller for \p model with \p control and one Params per component (in list order).
  /// \throws Error if the model or a parameter is invalid.
  ComposedController(const RobotModel<N>& model, const ControlParams& control, const typename Components::Params&... params);
  ComposedController(ComposedController&&) noexcept;             ///< Moves the controller (cheap).
  ComposedController& operator=(ComposedController&&) noexcept;  ///< Moves the controller (cheap).
  ~ComposedController();                                         ///< Frees the parts.

  /// The component of type \p C (the first of that type in the list). Drops the evaluation the next
  /// step() could reuse (ControlParams::reuse_evaluation): change a component through this
  /// reference before the next step(), not later.
  template <class C>
  [[nodiscard]] C& component() {
    static_assert(internal::index_of<C, Components...>() < sizeof...(Components), "component<C>(): C is not one of the components");
    reusable_ = false;
    return slot<internal::index_of<C, Components...>()>();
  }
  /// As component().
  template <class C>
  [[nodiscard]] const C& component() const {
    static_assert(internal::index_of<C, Components...>() < sizeof...(Components), "component<C>(): C is not one of the components");
    return slot<internal::index_of<C, Components...>()>();
  }
  /// The \p I-th component (as component<C>(), drops the reusable evaluation).
  template <std::size_t I>
  [[nodiscard]] auto& component() {
    reusable_ = false;
    return slot<I>();
  }
  /// The \p I-th component.
  template <std::size_t I>
  [[nodiscard]] const auto& component() const {
    return slot<I>();
  }

  /// The world whose obstacles repel the arm. It is referenced (keep it alive; moving and added
  /// obstacles are seen by later steps; call set_world again after adding obstacles so the buffers
  /// grow outside the control loop). nullptr removes it.
  void set_world(const World* world);
  /// As set_world(const World*).
  void set_world(const World& world) { set_world(&world); }
  /// The world (nullptr for none).
  [[nodiscard]] const World* world() const { return parts_->tick.world(); }

  /// One control tick of length \p dt (s) from \p state: evaluates the fabric, limits and integrates.
  /// \throws Error if the state or dt is not finite or dt ≤ 0, or the fabric is not finite (e.g. a
  /// non-finite obstacle).
  [[nodiscard]] FabricState<N> step(const FabricState<N>& state, double dt);

  /// Diagnostics of the last step.
  [[nodiscard]] const FabricDiagnostics& diagnostics() const { return diag_; }
  /// The workspace of the last step (Mₑ, forces, energies at the state step() was given).
  [[nodiscard]] const Workspace<N>& workspace() const;
  /// The shared kinematics of the last fabric evaluation (with the energy check: at the last state
  /// it evaluated, usually the returned one).
  [[nodiscard]] const TickKinematics<N>& kinematics() const { return parts_->tick; }
  /// The model.
  [[nodiscard]] const RobotModel<N>& model() const { return parts_->tick.model(); }
  /// The controller's own parameters.
  [[nodiscard]] const ControlParams& control_params() const { return control_; }
  /// Per-joint acceleration bound q̈′ = min(q̈_max, Δt q⃛_max / 2) (thesis eq. 3.8).
  [[nodiscard]] Vec<N> acceleration_bound(double dt) const { return fabrics::acceleration_bound(model(), dt); }

 private:
  using SlotsT = internal::Slots<N, std::index_sequence_for<Components...>, Components...>;
  /// Everything the tree references; never moves (held by unique_ptr).
  struct Parts {
    Parts(const RobotModel<N>& m, const ControlParams& c, const typename Components::Params&... p)
        : tick(m), slots(m, p...), damping{c.damping, c.metric_damping} {}
    TickKinematics<N> tick;
    SlotsT slots;
    MetricDamping damping;
  };
  /// The fabric tree over the parts, its workspace and the guard's buffers (defined below the class:
  /// only the controller's out-of-class members need the tree's type).
  struct Evaluator;

  template <std::size_t I>
  auto& slot() {
    using C = std::tuple_element_t<I, std::tuple<Components...>>;
    return static_cast<internal::Slot<I, C>&>(parts_->slots).value;
  }
  template <std::size_t I>
  const auto& slot() const {
    using C = std::tuple_element_t<I, std::tuple<Components...>>;
    return static_cast<const internal::Slot<I, C>&>(parts_->slots).value;
  }
  template <class F, std::size_t... I>
  void for_each_impl(F&& f, std::index_sequence<I...>) {
    (f(slot<I>()), ...);
  }
  template <class F>
  void for_each(F&& f) {
    for_each_impl(f, std::index_sequence_for<Components...>{});
  }

  /// (Mₑ + αI) rule, then the per-joint box with the clearance guard inside it.
  Vec<N> limited_acceleration(const FabricState<N>& st, double dt, const Mat<N, N>& M, const Vec<N>& f);
  /// Updates the kinematics and the components at (q, q̇) and evaluates the fabric into \p ws;
  /// false where it is not finite.
  bool evaluate_at(const Vec<N>& q, const Vec<N>& qd, Workspace<N>& ws);
  /// The energy check of ControlParams::energy_check on the step \p next from \p state.
  FabricState<N> energy_checked(const FabricState<N>& state, FabricState<N> next, double dt, double E0);
  /// The explicit second-order step (thesis eq. 3.13–3.14) of length \p h from \p s with acceleration \p a.
  static FabricState<N> explicit_step(const FabricState<N>& s, const Vec<N>& a, double h) {
    FabricState<N> next;
    next.q = s.q + h * s.qd + 0.5 * h * h * a;
    next.qd = s.qd + h * a;
    next.qdd = a;
    return next;
  }
  /// The fabric's own acceleration q̈ = −Mₑ⁻¹ f (no limiter).
  static Vec<N> fabric_acceleration(const Mat<N, N>& M, const Vec<N>& f) {
    internal::SmallLDLT<N> ldlt;
    if (ldlt.compute(M)) return -ldlt.solve(f);
    return -Eigen::LLT<Mat<N, N>>(M).solve(f);  // not numerically positive definite: as Eigen's LLT makes of it
  }
  /// Room for every pair the guard may gather, so steps do not allocate.
  void reserve_guard();

  /// Whether the last check's evaluation (Evaluator::ws_next) may stand for step(\p state)'s.
  bool can_reuse(const FabricState<N>& state) const;

  /// Every component's update() reads only the tick and its own members (ControlParams::reuse_evaluation).
  static constexpr bool kTickOnly = (internal::is_tick_only<Components>::value && ...);

  std::unique_ptr<Parts> parts_;          // components and kinematics (never move: the tree references them)
  std::unique_ptr<Evaluator> evaluator_;  // destroyed before parts_
  ControlParams control_;
  FabricDiagnostics diag_;
  bool reusable_ = false;                 // ws_next and the components hold the evaluation at (reuse_q_, reuse_qd_)
  Vec<N> reuse_q_ = Vec<N>::Zero(), reuse_qd_ = Vec<N>::Zero();
  std::vector<Obstacle> reuse_world_;     // the world's obstacles at that evaluation
};

// ComposedController's heavy members, out of the class (the .hxx pattern): in-class bodies are
// implicitly inline and an `extern template` does not stop their instantiation, these are not
// (fabrics/instantiate.hpp instantiates them once for N = 6 and 7).

template <int N, class... Components>
struct ComposedController<N, Components...>::Evaluator {
  template <std::size_t... I>
  static auto make_tree(const Parts& p, std::index_sequence<I...>) {
    const auto geometry = (... + internal::geometry_of(static_cast<const internal::Slot<I, Components>&>(p.slots).value));
    const auto forcing = (... + internal::forcing_of(static_cast<const internal::Slot<I, Components>&>(p.slots).value));
    return damp(force(energize(geometry), forcing), p.damping);
  }
  using Tree = decltype(make_tree(std::declval<const Parts&>(), std::index_sequence_for<Components...>{}));
  explicit Evaluator(const Parts& p) : tree(make_tree(p, std::index_sequence_for<Components...>{})) {}
  Tree tree;
  Workspace<N> ws;       // at the state step() was given
  Workspace<N> ws_next;  // the energy check's evaluations
  ClearanceGuardData<N> guard;
  Vec<N> lo, hi;         // the acceleration box of the last limited_acceleration
};

template <int N, class... Components>
ComposedController<N, Components...>::ComposedController(const RobotModel<N>& model, const ControlParams& control,
                                                         const typename Components::Params&... params)
    : parts_(std::make_unique<Parts>(internal::validated(model), internal::validated(control), params...)),
      evaluator_(std::make_unique<Evaluator>(*parts_)),
      control_(control) {
  reserve_guard();
}
template <int N, class... Components>
ComposedController<N, Components...>::ComposedController(ComposedController&&) noexcept = default;
template <int N, class... Components>
ComposedController<N, Components...>& ComposedController<N, Components...>::operator=(ComposedController&&) noexcept = default;
template <int N, class... Components>
ComposedController<N, Components...>::~ComposedController() = default;

template <int N, class... Components>
void ComposedController<N, Components...>::set_world(const World* world) {
  reusable_ = false;
  reuse_world_.reserve(world ? world->obstacles().capacity() : 0);
  parts_->tick.set_world(world);
  if (world) for_each([&](auto& c) {
      if constexpr (internal::has_reserve<std::decay_t<decltype(c)>>::value) c.reserve(*world);
    });
  reserve_guard();
}

template <int N, class... Components>
const Workspace<N>& ComposedController<N, Components...>::workspace() const {
  return evaluator_->ws;
}

template <int N, class... Components>
FabricState<N> ComposedController<N, Components...>::step(const FabricState<N>& state, double dt) {
  if (!(dt > 0 && std::isfinite(dt))) throw Error("FabricController::step: dt must be positive and finite");
  if (!state.q.allFinite() || !state.qd.allFinite()) throw Error("FabricController::step: state q or qd is not finite");
  Evaluator& e = *evaluator_;
  diag_.reused_evaluation = can_reuse(state);
  if (diag_.reused_evaluation)
    e.ws = e.ws_next;  // the components and the kinematics hold this state already
  else if (!evaluate_at(state.q, state.qd, e.ws))
    throw Error("FabricController::step: the fabric is not finite (check the world's obstacles and the goal)");
  reusable_ = false;  // ws_next is spent
  const Workspace<N>& ws = e.ws;
  diag_.energy = ws.L;
  diag_.potential = ws.psi;
  diag_.alpha_energize = ws.alpha;
  diag_.components = ComponentStats{};
  for_each([&](const auto& c) {
    if constexpr (internal::has_report<std::decay_t<decltype(c)>>::value) c.report(diag_.components);
  });
  const Vec<N> qdd = limited_acceleration(state, dt, ws.M, ws.f);
  const FabricState<N> next = explicit_step(state, qdd, dt);
  diag_.energy_evaluations = 0;
  diag_.energy_substeps = 1;
  diag_.energy_projected = diag_.energy_stopped = false;
  // The second line (the limiter, the state box, the guard) changed the fabric's step: its correction
  // stands, unchecked.
  const bool second_line = diag_.alpha_limit > 0 || diag_.clamped_joints > 0 || diag_.guarded_pairs > 0;
  if (!control_.energy_check || second_line) {
    diag_.energy_next = std::numeric_limits<double>::quiet_NaN();
    return next;
  }
  return energy_checked(state, next, dt, ws.L + ws.psi);
}

template <int N, class... Components>
bool ComposedController<N, Components...>::evaluate_at(const Vec<N>& q, const Vec<N>& qd, Workspace<N>& ws) {
  parts_->tick.update(q, qd);
  for_each([&](auto& c) { c.update(parts_->tick); });
  const Workspace<N>& w = evaluator_->tree.evaluate(JointState<N>{q, qd}, ws);
  const bool finite = w.f.allFinite() && w.M.allFinite() && std::isfinite(w.L) && std::isfinite(w.psi);
  reusable_ = false;
  if (kTickOnly && control_.reuse_evaluation && finite && &ws == &evaluator_->ws_next) {  // the check's: the next step may reuse it
    reuse_q_ = q;
    reuse_qd_ = qd;
    const World* world = parts_->tick.world();
    if (world) reuse_world_ = world->obstacles();  // within the room set_world reserved: no allocation
    reusable_ = true;
  }
  return finite;
}

template <int N, class... Components>
bool ComposedController<N, Components...>::can_reuse(const FabricState<N>& state) const {
  if (!kTickOnly || !control_.reuse_evaluation || !reusable_) return false;
  if (std::memcmp(state.q.data(), reuse_q_.data(), sizeof(double) * N) != 0 ||
      std::memcmp(state.qd.data(), reuse_qd_.data(), sizeof(double) * N) != 0)
    return false;
  const World* world = parts_->tick.world();
  if (!world) return true;
  return world->obstacles() == reuse_world_;  // Obstacle::operator==, every field
}

// The energy check (README "Guarantees": Stability). E = Hₑ + ψ with Hₑ = Lₑ, 2-homogeneous in q̇,
// so scaling the velocity by λ scales Hₑ by λ² and leaves ψ: where ψ(q′) ≤ E(s), the velocity
// λ = √((E(s) − ψ(q′)) / Hₑ(q′, q̇′)) gives E(s′) = E(s) exactly. Where not even that suffices the
// step overshot in position. The raw fabric first halves the step (the explicit step's velocity, and
// so its energy, is off by O(h²) per step), scales the velocity only at the smallest sub-step, and
// as the last resort stops (q̇ = 0: E = ψ(q) ≤ E(s), as Hₑ ≥ 0).
template <int N, class... Components>
FabricState<N> ComposedController<N, Components...>::energy_checked(const FabricState<N>& state, FabricState<N> next, double dt,
                                                                    double E0) {
  Evaluator& e = *evaluator_;
  Workspace<N>& w = e.ws_next;
  auto tol = [&](double E) { return control_.energy_tolerance * (1.0 + std::abs(E)); };
  bool ok = evaluate_at(next.q, next.qd, w);
  ++diag_.energy_evaluations;
  if (ok && w.L + w.psi <= E0 + tol(E0)) {
    diag_.energy_next = w.L + w.psi;
    return next;
  }
  // The velocity scale that brings E(s′) back to E(s) (0 where the fabric at s′ is not finite).
  auto energy_scale = [&](double E) {
    if (!ok || w.psi > E || !(w.L > 0)) return 0.0;
    return std::sqrt(std::min(1.0, (E - w.psi) / w.L));
  };
  const bool raw = !control_.limit_acceleration && !control_.enforce_state_limits;
  if (!raw) {
    // The limits come first: the effective acceleration (λq̇′ − q̇)/Δt = q̈ − (1 − λ)q̇′/Δt stays in the box.
    double u_max = 1.0;
    for (int j = 0; j < N; ++j) {
      const double v = next.qd[j] / dt;
      if (v > 0) u_max = std::min(u_max, (next.qdd[j] - e.lo[j]) / v);
      if (v < 0) u_max = std::min(u_max, (e.hi[j] - next.qdd[j]) / -v);
    }
    const double lambda = std::clamp(std::max(energy_scale(E0), 1.0 - std::max(u_max, 0.0)), 0.0, 1.0);
    // qd′ = λ(q̇ + Δt q̈) as q̇ + Δt·(effective acceleration), the acceleration kept in the box to the last bit
    next.qdd = ((lambda * next.qd - state.qd) / dt).cwiseMax(e.lo).cwiseMin(e.hi);
    next.qd = state.qd + dt * next.qdd;
    diag_.energy_projected = true;
    diag_.energy_next = ok ? w.psi + lambda * lambda * w.L : std::numeric_limits<double>::quiet_NaN();
    return next;
  }
  // The raw fabric: sub-steps of Δt/2^level, each checked.
  FabricState<N> s = state;  // start of the current sub-step, energy E
  double E = E0, t = 0.0, h = dt;
  Vec<N> a = next.qdd;  // the fabric's acceleration at s
  FabricState<N> cand = next;
  int level = 0;
  diag_.energy_substeps = 0;
  for (;;) {
    bool accepted = false, scaled = false;
    if (ok && w.L + w.psi <= E + tol(E)) {
      accepted = true;
    } else if (const double lambda = energy_scale(E); lambda > 0 && level >= control_.max_energy_halvings) {
      cand.qd *= lambda;  // the position overshoot is gone by now: drop the velocity's excess
      accepted = scaled = true;
      diag_.energy_projected = true;
    }
    if (accepted) {
      E = scaled ? E : w.L + w.psi;
      s = cand;
      t += h;
      ++diag_.energy_substeps;
      if (t >= dt * (1 - 1e-12)) break;
      if (scaled) ok = evaluate_at(s.q, s.qd, w), ++diag_.energy_evaluations;  // the acceleration at the scaled velocity
      if (!ok) break;  // the scaled state's fabric is not finite: end the tick there
      a = fabric_acceleration(w.M, w.f);
    } else if (level < control_.max_energy_halvings) {
      ++level;
      h *= 0.5;
    } else {  // the last resort: stop where the sub-step started (E = ψ(q) ≤ E(s))
      s.qd.setZero();
      diag_.energy_stopped = true;
      break;
    }
    h = std::min(h, dt - t);
    cand = explicit_step(s, a, h);
    ok = evaluate_at(cand.q, cand.qd, w);
    ++diag_.energy_evaluations;
  }
  diag_.energy_next = E;
  FabricState<N> out;
  out.q = s.q;
  out.qd = s.qd;
  out.qdd = (s.qd - state.qd) / dt;
  return out;
}

template <int N, class... Components>
Vec<N> ComposedController<N, Components...>::limited_acceleration(const FabricState<N>& st, double dt, const Mat<N, N>& M,
                                                                  const Vec<N>& f) {
  const Vec<N> bound = acceleration_bound(dt);
  Vec<N> a;
  diag_.alpha_limit = 0.0;
  if (control_.limit_acceleration) {
    const LimitedAcceleration<N> r = limit_acceleration(M, f, bound);
    a = r.qdd;
    diag_.alpha_limit = r.alpha;
  } else {
    a = fabric_acceleration(M, f);
  }
  diag_.clamped_joints = 0;
  diag_.guarded_pairs = 0;
  Vec<N>& lo = evaluator_->lo;
  Vec<N>& hi = evaluator_->hi;
  if (!control_.enforce_state_limits) {
    lo = -bound, hi = bound;  // the box the energy check keeps to
    return a;
  }
  joint_box(model(), st.q, st.qd, dt, bound, Vec<N>(control_.velocity_scale * model().qd_max), lo, hi);
  if (control_.guard.enabled) {
    ClearanceGuardData<N>& g = evaluator_->guard;
    g.clear();
    for_each([&](const auto& c) {
      if constexpr (internal::has_guard_pairs<std::decay_t<decltype(c)>, N>::value) guard_gather(g, c.guard_pairs(), dt, bound, control_.guard);
    });
    diag_.guarded_pairs = guard_project(g, lo, hi, control_.guard, a);
  }
  for (int j = 0; j < N; ++j) {
    const double c = std::clamp(a[j], lo[j], hi[j]);
    if (c != a[j]) ++diag_.clamped_joints;
    a[j] = c;
  }
  return a;
}

template <int N, class... Components>
void ComposedController<N, Components...>::reserve_guard() {
  int n = 0;
  for_each([&](const auto& c) {
    if constexpr (internal::has_guard_pairs<std::decay_t<decltype(c)>, N>::value) n += c.guard_pairs().capacity();
  });
  evaluator_->guard.reserve(n);
}

/// The posture of set_goal_with_posture.
struct PostureParams {
  /// Forcing gain (N·m at saturation, sharpness JointAttractorParams::forcing_sharpness) toward the
  /// posture. The posture has the goal pose, so this potential and the end-effector forcing share
  /// their minimum; it pulls the arm along a joint-space path that a joint-limit corner or a wrist
  /// flip cannot trap.
  double forcing_gain = 50.0;
  /// Inverse kinematics of the posture (seeded at the current configuration, then random restarts).
  IkOptions ik;
  /// Clearance (m) the posture must keep from the world's obstacles (self-collision sphere pairs must
  /// merely not overlap). 0: grasp-like goals lie millimetres from an object.
  double clearance = 0.0;

  /// \throws Error naming the field that is out of range.
  void validate() const {
    if (!(forcing_gain >= 0 && std::isfinite(forcing_gain))) throw Error("PostureParams::forcing_gain must be >= 0");
    if (!(clearance >= 0 && std::isfinite(clearance))) throw Error("PostureParams::clearance must be >= 0");
  }
};

/// Every parameter of the default composition, one member per component (defaults tuned on the
/// bundled Panda at 60 Hz; README "Parameters" says how).
struct FabricParams {
  EeAttractorParams ee;              ///< end-effector attractor (thesis 3.3.1)
  JointAttractorParams joint;        ///< joint-space attractor (thesis 3.3.2)
  PostureParams posture;             ///< the posture of set_goal_with_posture
  ObstacleRepulsionParams obstacle;  ///< sphere–obstacle repulsion (thesis 3.3.3)
  SelfRepulsionParams self;          ///< self-collision repulsion
  LimitRepulsionParams limits;       ///< joint-limit barriers
  ControlParams control;             ///< damping, limits, clearance guard

  /// \throws Error naming the field that is out of range.
  void validate() const {
    ee.validate();
    posture.validate();
    obstacle.validate("FabricParams::obstacle");
    obstacle.approach.validate("FabricParams::obstacle");
    self.validate("FabricParams::self");
    limits.validate("FabricParams::limits");
    control.validate();
  }
};

/// The thesis's default components for DOF N, followed by \p Extra.
template <int N, class... Extra>
using DefaultComposition =
    ComposedController<N, EeAttractor<N>, JointAttractor<N>, ObstacleRepulsion<N>, SelfRepulsion<N>, LimitRepulsion<N>, Extra...>;

/// The assembled fabric controller for a RobotModel<N>: the thesis's default composition plus the
/// user's components \p Extra (each with its own Params, given after the FabricParams).
template <int N, class... Extra>
class FabricController : public DefaultComposition<N, Extra...> {
  using Base = DefaultComposition<N, Extra...>;

 public:
  /// Controller for \p model (referenced, must outlive the controller) with \p params and
  /// default-constructed parameters for \p Extra. The goal starts at the tip pose of
  /// model.q_neutral, the joint target at model.q_neutral. \throws Error if a parameter is out of range.
  explicit FabricController(const RobotModel<N>& model, const FabricParams& params = {})
      : Base(model, internal::validated(params).control, params.ee, params.joint, params.obstacle, params.self, params.limits,
             typename Extra::Params{}...),
        params_(params) {}
  /// As above with the parameters of each extra component, in the order of \p Extra.
  template <class... P, std::enable_if_t<sizeof...(P) == sizeof...(Extra) && (sizeof...(P) > 0), int> = 0>
  FabricController(const RobotModel<N>& model, const FabricParams& params, const P&... extra)
      : Base(model, internal::validated(params).control, params.ee, params.joint, params.obstacle, params.self, params.limits, extra...),
        params_(params) {}

 public:
  /// Goal pose X_BG of the tip frame (base frame). Ends any posture.
  /// \throws Error if not finite or not a rigid pose.
  void set_goal(const Eigen::Isometry3d& X_BG) { set_goal(X_BG, this->model().tip_frame); }
  /// Goal pose for the frame called \p frame_name (e.g. "panda_hand_tcp"). \throws Error on an unknown frame.
  void set_goal(const Eigen::Isometry3d& X_BG, const std::string& frame_name) { set_goal(X_BG, this->model().frame_index(frame_name)); }
  /// Goal pose for frame index \p frame. Ends any posture (a new goal never keeps pulling toward an
  /// old goal's posture). The goal approach (GoalApproachParams) relieves the spheres of the
  /// frame's link as they arrive at their goal positions; set_approach_configuration extends it
  /// to every sphere.
  void set_goal(const Eigen::Isometry3d& X_BG, int frame) {
    ee().set_goal(X_BG, frame);
    joint().clear_posture();
    obstacle_repulsion().set_goal_pose(X_BG, frame);
  }
  /// The current goal pose.
  [[nodiscard]] const Eigen::Isometry3d& goal() const { return ee().goal(); }

  /// Goal pose X_BG of the tip frame plus a posture: solves inverse kinematics for the goal
  /// (solve_ik with PostureParams::ik, seeded at \p q_current, usually the robot's present
  /// configuration), rejecting configurations whose self-collision spheres overlap or that come
  /// closer than PostureParams::clearance to the world's obstacles; on success the joint attractor
  /// pulls toward the solution with PostureParams::forcing_gain until the next set_goal,
  /// set_joint_target or set_joint_attractor_gains, and the goal approach knows every sphere's goal
  /// position (set_approach_configuration). With no solution only the goal is set. Costs
  /// about 0.05–2 ms: call it when the goal changes, not every tick.
  /// \throws Error as set_goal, or if q_current is not finite.
  IkResult<N> set_goal_with_posture(const Eigen::Isometry3d& X_BG, const Vec<N>& q_current) {
    return set_goal_with_posture(X_BG, q_current, this->model().tip_frame);
  }
  /// As set_goal_with_posture for frame index \p frame.
  IkResult<N> set_goal_with_posture(const Eigen::Isometry3d& X_BG, const Vec<N>& q_current, int frame);

  /// The configuration \p q_goal the arm will have at the goal (from a planner, a grasp database, an
  /// IK of the user's own; set_goal_with_posture calls it with its solution): the goal approach then
  /// relieves every sphere near its goal position, not only the goal frame's link's, so a goal whose
  /// arm lies millimetres from an object is reached. It pulls nothing toward \p q_goal (the joint
  /// attractor is unchanged). Call it after set_goal, which resets it. \throws Error if not finite.
  void set_approach_configuration(const Vec<N>& q_goal) { obstacle_repulsion().set_goal_configuration(q_goal); }

  /// Joint-space target q_d of the joint attractor; ends any posture. \throws Error if not finite.
  void set_joint_target(const Vec<N>& q_target) { joint().set_target(q_target); }
  /// Gains of the joint-space attractor: \p geometry (its geometry term) and \p forcing (its forcing
  /// potential); 0 and 0 switch it off; ends any posture. \throws Error if either is negative or not finite.
  void set_joint_attractor_gains(double geometry, double forcing) { joint().set_gains(geometry, forcing); }

  /// The parameters.
  [[nodiscard]] const FabricParams& params() const { return params_; }
  /// The end-effector attractor.
  [[nodiscard]] EeAttractor<N>& ee() { return this->template component<0>(); }
  /// The end-effector attractor.
  [[nodiscard]] const EeAttractor<N>& ee() const { return this->template component<0>(); }
  /// The joint-space attractor.
  [[nodiscard]] JointAttractor<N>& joint() { return this->template component<1>(); }
  /// The joint-space attractor.
  [[nodiscard]] const JointAttractor<N>& joint() const { return this->template component<1>(); }
  /// The obstacle repulsion.
  [[nodiscard]] const ObstacleRepulsion<N>& obstacles() const { return this->template component<2>(); }
  /// The obstacle repulsion (its goal approach can be set directly).
  [[nodiscard]] ObstacleRepulsion<N>& obstacle_repulsion() { return this->template component<2>(); }
  /// The self-collision repulsion.
  [[nodiscard]] const SelfRepulsion<N>& self_collision() const { return this->template component<3>(); }
  /// The joint-limit barriers.
  [[nodiscard]] const LimitRepulsion<N>& limits() const { return this->template component<4>(); }

 private:
  FabricParams params_;
};

template <int N, class... Extra>
IkResult<N> FabricController<N, Extra...>::set_goal_with_posture(const Eigen::Isometry3d& X_BG, const Vec<N>& q_current, int frame) {
  set_goal(X_BG, frame);
  const RobotModel<N>& m = this->model();
  const double margin = params_.posture.clearance;
  const World* world = this->world();
  KinematicsData<N> kin(m);
  auto clear = [&](const Vec<N>& q) {
    forward_kinematics(m, kin, q);
    sphere_kinematics(m, kin);
    return !self_spheres_overlap(m, kin) && !(world && sphere_clearance(m, kin, *world) < margin);
  };
  const IkResult<N> r = solve_ik(m, frame, X_BG, q_current, params_.posture.ik, clear);
  if (r.success) {
    joint().set_posture(r.q, params_.posture.forcing_gain);
    set_approach_configuration(r.q);
  }
  return r;
}


/// The explicit instantiations of this header (the default composition) for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_CONTROLLER_TEMPLATES(EXTERN, N) \
  EXTERN template class ComposedController<N, EeAttractor<N>, JointAttractor<N>, ObstacleRepulsion<N>, SelfRepulsion<N>, LimitRepulsion<N>>; \
  EXTERN template class FabricController<N>;

FABRICS_EXTERN_COMMON_DOFS(FABRICS_CONTROLLER_TEMPLATES)

}  // namespace fabrics
