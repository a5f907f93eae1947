/// \file
/// The thesis's fabric components (section 3.3) as task maps over one shared kinematics pass:
/// end-effector attractor points, distance-space repulsion from obstacles (every robot sphere ×
/// nearby obstacle), self-collision sphere pairs and joint limits. Every map here is
/// *precomputed*: ComponentKinematics::update fills their TaskStates once per control tick from a
/// single forward-kinematics pass, and the expression tree only reads them. Units: SI.
#pragma once

#include <fabrics/core/expressions.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/world/world.hpp>

#include <limits>
#include <vector>

namespace fabrics {

/// A task map whose state was computed beforehand (one kinematics pass serves every term).
template <int D, int N>
struct PrecomputedMap {
  /// Dimension of the task space.
  static constexpr int dim = D;
  TaskState<D, N> state;  ///< the state evaluate() returns
  /// Copies the state.
  template <class Ctx>
  void evaluate(const Ctx& /*ctx*/, TaskState<D, N>& out) const {
    out = state;
  }
};

/// A runtime-sized batch of precomputed scalar distance states (storage reserved up front).
template <int N>
struct PrecomputedBatch : BatchMapTag {
  /// Dimension of each element's task space.
  static constexpr int dim = 1;
  std::vector<TaskState<1, N>> states;  ///< active elements of this tick
  /// Number of active elements.
  [[nodiscard]] int size() const { return static_cast<int>(states.size()); }
  /// Copies element \p k.
  template <class Ctx>
  void evaluate(const Ctx& /*ctx*/, int k, TaskState<1, N>& out) const {
    out = states[k];
  }
};

/// Which pairs and limits the repulsion terms consider, and what the tick measured.
struct ComponentStats {
  int obstacle_pairs = 0;   ///< sphere–obstacle pairs within activation and approaching
  int self_pairs = 0;       ///< self sphere pairs within activation and approaching
  int limit_barriers = 0;   ///< joint-limit barriers within activation and approaching
  double min_clearance = std::numeric_limits<double>::infinity();       ///< min sphere–obstacle distance seen (m)
  double min_self_clearance = std::numeric_limits<double>::infinity();  ///< min self pair distance seen (m)
};

/// Activation distances of the repulsion terms.
struct ActivationParams {
  /// Obstacle barriers act on sphere–obstacle pairs closer than this (m). 0.5 m follows NVIDIA's
  /// FABRICS; beyond it the barrier's force is small next to the attractors.
  double obstacle = 0.5;
  /// Self-collision barriers act on approaching sphere pairs closer than this (m). The hand can
  /// sweep past the shoulder at 1–2 m/s when the elbow folds (goals low and close to the base): a
  /// 0.1 m range left only 3–4 ticks at 60 Hz to brake, and the MotionBenchMaker Panda baseline
  /// showed 28–34 % self collisions in the box and thin-bookshelf scenes; 0.3 m removes them
  /// (README baseline) at the price of more active pairs per step.
  double self = 0.3;
  /// Joint-limit barriers act within this distance of a limit (rad or m).
  double joint_limit = 0.5;
  /// The forcing copies of the barriers are evaluated only within this distance (m or rad); the
  /// default forcing ramps have faded to < 1e-4 of their peak there.
  double forcing = 0.25;
};

/// Computes, from one kinematics pass, every precomputed task map of the thesis's fabric.
template <int N>
class ComponentKinematics {
 public:
  /// Points of the end-effector attractor.
  static constexpr int kPoints = 3;

  std::array<PrecomputedMap<3, N>, kPoints> ee_points;  ///< the three attractor points
  PrecomputedBatch<N> obstacle_pairs;                   ///< approaching sphere–obstacle pairs (barrier terms)
  PrecomputedBatch<N> self_pairs;                       ///< approaching sphere–sphere pairs
  PrecomputedBatch<N> joint_limits;                     ///< joints approaching a limit
  PrecomputedBatch<N> obstacle_close;                   ///< pairs within forcing range (forcing terms)
  PrecomputedBatch<N> self_close;                       ///< self pairs within forcing range
  PrecomputedBatch<N> limits_close;                     ///< limits within forcing range
  KinematicsData<N> kin;                                ///< the shared kinematics pass
  ComponentStats stats;                                 ///< what the last update saw

  /// Prepares buffers for \p model; the attractor points are frame \p frame's origin and the points
  /// \p point_offset (m) along its x and y axes.
  ComponentKinematics(const RobotModel<N>& model, int frame, double point_offset) : kin(model), model_(&model) {
    set_frame(frame, point_offset);
    sphere_vel_.setZero(static_cast<Eigen::Index>(model.spheres.size()), 3);
    // link bounding spheres, in link frames
    for (int k = -1; k < N; ++k) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      int n = 0;
      for (const CollisionSphere& s : model.spheres)
        if (s.link == k) {
          c += s.center;
          ++n;
        }
      double r = 0;
      if (n > 0) c /= n;
      for (const CollisionSphere& s : model.spheres)
        if (s.link == k) r = std::max(r, (s.center - c).norm() + s.radius);
      link_center_[k + 1] = c;
      link_radius_[k + 1] = n > 0 ? r : -1.0;
    }
    // self pairs grouped by link pair
    std::vector<std::pair<int, int>> sorted = model.self_pairs;
    auto key = [&](const std::pair<int, int>& p) {
      const int a = model.spheres[p.first].link, b = model.spheres[p.second].link;
      return std::make_pair(std::min(a, b), std::max(a, b));
    };
    std::stable_sort(sorted.begin(), sorted.end(), [&](const auto& x, const auto& y) { return key(x) < key(y); });
    self_sorted_ = sorted;
    for (size_t i = 0; i < sorted.size(); ++i) {
      if (i == 0 || key(sorted[i]) != key(sorted[i - 1]))
        self_groups_.push_back(SelfGroup{key(sorted[i]).first, key(sorted[i]).second, static_cast<int>(i), static_cast<int>(i)});
      self_groups_.back().end = static_cast<int>(i) + 1;
    }
    self_pairs.states.reserve(sorted.size());
    self_close.states.reserve(sorted.size());
    joint_limits.states.reserve(2 * N);
    limits_close.states.reserve(2 * N);
    reserve_obstacles(16);
  }

  /// Uses frame \p frame (index into model.frames) and \p point_offset for the attractor points.
  void set_frame(int frame, double point_offset) {
    frame_ = frame;
    offsets_[0].setZero();
    offsets_[1] = Eigen::Vector3d(point_offset, 0, 0);
    offsets_[2] = Eigen::Vector3d(0, point_offset, 0);
  }
  /// The attractor points' offsets in the goal frame.
  [[nodiscard]] const std::array<Eigen::Vector3d, kPoints>& point_offsets() const { return offsets_; }
  /// The frame the attractor points are fixed on.
  [[nodiscard]] int frame() const { return frame_; }

  /// Reserves room for \p obstacles obstacles, so updates do not allocate.
  void reserve_obstacles(int obstacles) {
    const size_t n = std::max<size_t>(1, model_->spheres.size() * static_cast<size_t>(std::max(obstacles, 1)));
    obstacle_pairs.states.reserve(n);
    obstacle_close.states.reserve(n);
  }

  /// One kinematics pass at (q, q̇) and every task state of the tick.
  void update(const Vec<N>& q, const Vec<N>& qd, const World* world, const ActivationParams& act) {
    const RobotModel<N>& m = *model_;
    forward_kinematics(m, kin, q, qd);
    sphere_kinematics(m, kin);
    sphere_jdot_qdot(m, kin);
    for (int c = 0; c < 3; ++c) sphere_vel_.col(c).noalias() = kin.sphere_J[c] * qd;  // once per tick, not per pair
    stats = ComponentStats{};
    // end-effector points
    const Frame& f = m.frames[frame_];
    const Eigen::Isometry3d X = f.link < 0 ? f.X_link_frame : kin.X_BL[f.link] * f.X_link_frame;
    for (int k = 0; k < kPoints; ++k) {
      TaskState<3, N>& ts = ee_points[k].state;
      const Eigen::Vector3d p = X * offsets_[k];
      Mat<6, N> J6;
      point_jacobian(m, kin, f.link, p, J6);
      ts.x = p;
      ts.J = J6.template topRows<3>();
      ts.xd = ts.J * qd;
      ts.Jdot_qdot = point_jdot_qdot(kin, f.link, p);
    }
    forcing_range_ = act.forcing;
    update_obstacles(world, act.obstacle);
    update_self(act.self);
    update_limits(q, qd, act.joint_limit);
  }

 private:
  struct SelfGroup {
    int link_a, link_b, begin, end;
  };

  Eigen::Vector3d sphere_center(int s) const { return kin.sphere_centers.row(s).transpose(); }
  Eigen::Vector3d sphere_accel(int s) const { return kin.sphere_jdot_qdot.row(s).transpose(); }
  Eigen::Vector3d sphere_velocity(int s) const { return sphere_vel_.row(s).transpose(); }
  /// nᵀ J_s as a row.
  Mat<1, N> project(const Eigen::Vector3d& n, int s) const {
    return n.x() * kin.sphere_J[0].row(s) + n.y() * kin.sphere_J[1].row(s) + n.z() * kin.sphere_J[2].row(s);
  }
  Eigen::Vector3d link_center_world(int k) const {
    return k < 0 ? link_center_[0] : Eigen::Vector3d(kin.X_BL[k] * link_center_[k + 1]);
  }

  void update_obstacles(const World* world, double activation) {
    obstacle_pairs.states.clear();
    obstacle_close.states.clear();
    if (!world) return;
    const RobotModel<N>& m = *model_;
    for (const Obstacle& ob : world->obstacles()) {
      const Aabb box = ob.aabb();
      for (int k = -1; k < N; ++k) {
        if (link_radius_[k + 1] < 0) continue;
        const double reach = link_radius_[k + 1] + activation;
        if (box.squared_distance(link_center_world(k)) > reach * reach) continue;  // broad phase: link
        const int b = kin.link_begin[k + 1], e = kin.link_begin[k + 2];
        for (int s = b; s < e; ++s) {
          const Eigen::Vector3d c = sphere_center(s);
          const double r = m.spheres[s].radius;
          if (box.squared_distance(c) > (r + activation) * (r + activation)) continue;  // broad phase: sphere
          const Eigen::Vector3d rel = sphere_velocity(s) - ob.velocity_at(c);
          const SurfaceQuery sq = ob.surface(c, rel, r + activation);  // normal and curvature only in range
          const double x = sq.distance - r;
          stats.min_clearance = std::min(stats.min_clearance, x);
          if (!sq.full || x >= activation) continue;
          const double xd = sq.normal.dot(rel);
          const bool close = x < forcing_range_;
          if (!(xd < 0) && !close) continue;  // moving away: the barrier term is off
          TaskState<1, N> ts;
          ts.x[0] = x;
          ts.J = project(sq.normal, s);
          ts.xd[0] = xd;
          ts.Jdot_qdot[0] = sq.normal.dot(sphere_accel(s)) + sq.curvature;
          if (ts.xd[0] < 0) obstacle_pairs.states.push_back(ts);
          if (close) obstacle_close.states.push_back(ts);
        }
      }
    }
    stats.obstacle_pairs = obstacle_pairs.size();
  }

  void update_self(double activation) {
    self_pairs.states.clear();
    self_close.states.clear();
    const RobotModel<N>& m = *model_;
    for (const SelfGroup& g : self_groups_) {
      const double reach = link_radius_[g.link_a + 1] + link_radius_[g.link_b + 1] + activation;
      if ((link_center_world(g.link_a) - link_center_world(g.link_b)).squaredNorm() > reach * reach) continue;
      for (int i = g.begin; i < g.end; ++i) {
        const int a = self_sorted_[i].first, b = self_sorted_[i].second;
        const Eigen::Vector3d delta = sphere_center(a) - sphere_center(b);
        const double rr = m.spheres[a].radius + m.spheres[b].radius;
        const double d2 = delta.squaredNorm();
        if (d2 >= (rr + activation) * (rr + activation)) {  // cheap rejection before the square root
          if (d2 < (rr + stats.min_self_clearance) * (rr + stats.min_self_clearance))
            stats.min_self_clearance = std::sqrt(d2) - rr;
          continue;
        }
        const double rho = std::sqrt(d2);
        const double x = rho - rr;
        stats.min_self_clearance = std::min(stats.min_self_clearance, x);
        if (x >= activation || rho < 1e-9) continue;
        const Eigen::Vector3d n = delta / rho;
        const Eigen::Vector3d dv = sphere_velocity(a) - sphere_velocity(b);
        const double xd = n.dot(dv);
        const bool close = x < forcing_range_;
        if (!(xd < 0) && !close) continue;  // separating and outside the forcing range: no term
        TaskState<1, N> ts;
        ts.x[0] = x;
        ts.J = project(n, a) - project(n, b);
        ts.xd[0] = xd;
        ts.Jdot_qdot[0] = n.dot(sphere_accel(a) - sphere_accel(b)) + (dv.squaredNorm() - std::pow(n.dot(dv), 2)) / rho;
        if (ts.xd[0] < 0) self_pairs.states.push_back(ts);
        if (close) self_close.states.push_back(ts);
      }
    }
    stats.self_pairs = self_pairs.size();
  }

  void update_limits(const Vec<N>& q, const Vec<N>& qd, double activation) {
    joint_limits.states.clear();
    limits_close.states.clear();
    const RobotModel<N>& m = *model_;
    for (int j = 0; j < N; ++j) {
      if (m.joint_types[j] == JointType::Continuous) continue;
      for (int side = 0; side < 2; ++side) {
        const double x = side == 0 ? q[j] - m.q_min[j] : m.q_max[j] - q[j];
        if (x >= activation) continue;
        TaskState<1, N> ts;
        ts.x[0] = x;
        ts.J.setZero();
        ts.J(0, j) = side == 0 ? 1.0 : -1.0;
        ts.xd[0] = ts.J(0, j) * qd[j];
        ts.Jdot_qdot[0] = 0.0;
        if (ts.xd[0] < 0) joint_limits.states.push_back(ts);
        if (x < forcing_range_) limits_close.states.push_back(ts);
      }
    }
    stats.limit_barriers = joint_limits.size();
  }

  const RobotModel<N>* model_;
  double forcing_range_ = 0.25;
  int frame_ = 0;
  std::array<Eigen::Vector3d, kPoints> offsets_;
  std::array<Eigen::Vector3d, N + 1> link_center_;
  std::array<double, N + 1> link_radius_;
  std::vector<std::pair<int, int>> self_sorted_;
  std::vector<SelfGroup> self_groups_;
  Eigen::Matrix<double, Eigen::Dynamic, 3> sphere_vel_;  // J_s q̇ of every sphere centre, this tick
};

}  // namespace fabrics
