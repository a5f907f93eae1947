/// \file
/// The definitions of urdf.hpp's compiled functions (read_urdf, urdf_chain_dof) and the urdfdom
/// parse they share. Included by urdf.hpp in header-only use, and once by fabrics::instantiations
/// (fabrics/compiled.hpp), where FABRICS_COMPILED makes them ordinary external functions.
#pragma once

#include <fabrics/robot/urdf.hpp>
#include <fabrics/robot/sphere_cover.hpp>
#include <fabrics/robot/sphere_file.hpp>
#include <fabrics/robot/stl.hpp>

#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <set>

namespace fabrics {

namespace internal {

inline Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  X.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return X;
}

inline std::string dir_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

/// A mesh URI as a readable file: absolute paths and file:// as they are; relative paths and
/// package://PKG/REST are looked up next to the URDF (REST, PKG/REST, ../REST). "" if none exists.
inline std::string resolve_mesh(const std::string& uri, const std::string& urdf_path) {
  const std::string dir = dir_of(urdf_path);
  std::vector<std::string> candidates;
  if (uri.rfind("file://", 0) == 0) {
    candidates.push_back(uri.substr(7));
  } else if (uri.rfind("package://", 0) == 0) {
    const std::string rest = uri.substr(10);
    const auto slash = rest.find('/');
    candidates.push_back(dir + "/" + rest);
    if (slash != std::string::npos) {
      candidates.push_back(dir + "/" + rest.substr(slash + 1));
      candidates.push_back(dir + "/../" + rest.substr(slash + 1));
    }
  } else if (!uri.empty() && uri[0] == '/') {
    candidates.push_back(uri);
  } else {
    candidates.push_back(dir + "/" + uri);
  }
  for (const std::string& c : candidates)
    if (std::ifstream(c).good()) return c;
  return "";
}

/// A hint for a file urdfdom refused: the first revolute/prismatic joint without <limit>.
inline std::string diagnose_urdf(const std::string& path) {
  std::ifstream in(path);
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (size_t pos = xml.find("<joint"); pos != std::string::npos; pos = xml.find("<joint", pos + 6)) {
    const size_t head_end = xml.find('>', pos);
    if (head_end == std::string::npos) break;
    const std::string head = xml.substr(pos, head_end - pos);
    if (head.find("\"revolute\"") == std::string::npos && head.find("'revolute'") == std::string::npos &&
        head.find("\"prismatic\"") == std::string::npos && head.find("'prismatic'") == std::string::npos)
      continue;
    const size_t end = xml.find("</joint>", head_end);
    const std::string body = xml.substr(head_end, end == std::string::npos ? std::string::npos : end - head_end);
    if (body.find("<limit") != std::string::npos) continue;
    const size_t n = head.find("name=");
    std::string name = "?";
    if (n != std::string::npos && n + 6 < head.size()) {
      const char quote = head[n + 5];
      name = head.substr(n + 6, head.find(quote, n + 6) - (n + 6));
    }
    return ": joint '" + name + "' is revolute or prismatic without <limit> (use type continuous for an unlimited joint)";
  }
  return "";
}

/// Where a link sits: the moving link (or −1 for the base) it is rigidly attached to, and its pose there.
struct LinkPlacement {
  int owner = -1;
  Eigen::Isometry3d X_owner_link = Eigen::Isometry3d::Identity();
};

/// A parsed URDF and its checked chain base → tip. urdfdom links hold their children by shared_ptr,
/// so a parent loop in the file (which it accepts) is a reference cycle: the destructor breaks every
/// link's child lists, loaded or not, so nothing leaks.
struct UrdfChain {
  urdf::ModelInterfaceSharedPtr model;
  std::vector<urdf::JointConstSharedPtr> joints;  ///< base to tip, fixed joints included
  int movable = 0;                                ///< revolute, continuous and prismatic joints
  UrdfChain() = default;
  UrdfChain(const UrdfChain&) = delete;
  UrdfChain& operator=(const UrdfChain&) = delete;
  ~UrdfChain() {
    if (model)
      for (auto& kv : model->links_)
        if (kv.second) kv.second->child_links.clear(), kv.second->child_joints.clear();
  }
};

/// Parses \p path into \p out and finds the chain \p base_link → \p tip_link (not templated on the
/// DOF: the parse is compiled once). \throws Error (prefixed by \p who) when the file is missing or
/// unparsable, a link is unknown, the tip is not below the base, the links form a loop, or a chain
/// joint is floating, planar or of unknown type.
inline void parse_urdf_chain(const std::string& path, const std::string& base_link, const std::string& tip_link, const std::string& who,
                             UrdfChain& out) {
  {
    std::ifstream probe(path);
    if (!probe) throw Error(who + ": file cannot be opened");
  }
  out.model = urdf::parseURDFFile(path);
  if (!out.model) throw Error(who + ": not a valid URDF (urdfdom could not parse it)" + diagnose_urdf(path));
  const urdf::LinkConstSharedPtr base = out.model->getLink(base_link);
  if (!base) throw Error(who + ": unknown base link '" + base_link + "'");
  const urdf::LinkConstSharedPtr tip = out.model->getLink(tip_link);
  if (!tip) throw Error(who + ": unknown tip link '" + tip_link + "'");
  std::vector<urdf::JointConstSharedPtr>& chain = out.joints;
  for (urdf::LinkConstSharedPtr l = tip; l != base; l = l->getParent()) {
    if (!l->parent_joint || !l->getParent())
      throw Error(who + ": tip link '" + tip_link + "' is not below base link '" + base_link + "'");
    if (chain.size() > out.model->links_.size())  // a parent cycle urdfdom let through
      throw Error(who + ": the links above '" + tip_link + "' form a loop (link '" + l->name + "')");
    chain.insert(chain.begin(), l->parent_joint);
  }
  for (const auto& j : chain) {
    switch (j->type) {
      case urdf::Joint::REVOLUTE:
      case urdf::Joint::CONTINUOUS:
      case urdf::Joint::PRISMATIC:
        ++out.movable;
        break;
      case urdf::Joint::FIXED:
        break;
      case urdf::Joint::FLOATING:
        throw Error(who + ": joint '" + j->name + "' in the chain is floating (only revolute, continuous, prismatic, fixed)");
      case urdf::Joint::PLANAR:
        throw Error(who + ": joint '" + j->name + "' in the chain is planar (only revolute, continuous, prismatic, fixed)");
      default:
        throw Error(who + ": joint '" + j->name + "' in the chain has an unknown type");
    }
  }
}

}  // namespace internal

namespace internal {

FABRICS_COMPILED UrdfDescription read_urdf(const std::string& path, const std::string& base_link, const std::string& tip_link,
                                 const UrdfOptions& options, int dof) {
  const std::string who = "load_urdf('" + path + "')";
  internal::UrdfChain parsed;
  internal::parse_urdf_chain(path, base_link, tip_link, who, parsed);
  const urdf::ModelInterfaceSharedPtr& urdf = parsed.model;
  const std::vector<urdf::JointConstSharedPtr>& chain = parsed.joints;
  std::set<std::string> chain_joints;
  for (const auto& j : chain) chain_joints.insert(j->name);
  if (parsed.movable != dof)
    throw Error(who + ": the chain '" + base_link + "' -> '" + tip_link + "' has " + std::to_string(parsed.movable) +
                " movable joints, but the model was asked for N = " + std::to_string(dof));

  UrdfDescription m;
  m.name = urdf->getName();
  m.joints.resize(parsed.movable);
  std::map<std::string, internal::LinkPlacement> placement;
  placement[base_link] = {};

  // Chain joints.
  int i = 0;
  for (const auto& j : chain) {
    const internal::LinkPlacement& parent = placement.at(j->parent_link_name);
    const Eigen::Isometry3d X_owner_joint = parent.X_owner_link * internal::to_isometry(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::FIXED) {
      placement[j->child_link_name] = {parent.owner, X_owner_joint};
      continue;
    }
    if (parent.owner != i - 1) throw Error(who + ": internal error: chain order");
    const std::string jw = who + ": joint '" + j->name + "'";
    UrdfJoint& out = m.joints[i];
    out.name = j->name;
    out.link = j->child_link_name;
    out.origin = X_owner_joint;
    const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
    if (!(axis.norm() > 1e-9)) throw Error(jw + ": zero axis");
    out.axis = axis.normalized();
    out.type = j->type == urdf::Joint::PRISMATIC ? JointType::kPrismatic
                       : j->type == urdf::Joint::CONTINUOUS ? JointType::kContinuous
                                                            : JointType::kRevolute;
    if (!j->limits) {
      if (j->type != urdf::Joint::CONTINUOUS) throw Error(jw + ": revolute/prismatic joint without <limit>");
      throw Error(jw + ": continuous joint without <limit> (its velocity and effort limits are needed)");
    }
    if (j->type == urdf::Joint::CONTINUOUS) {
      out.q_min = -std::numeric_limits<double>::infinity();
      out.q_max = std::numeric_limits<double>::infinity();
    } else {
      if (!(j->limits->lower < j->limits->upper))
        throw Error(jw + ": position limits lower " + std::to_string(j->limits->lower) + " >= upper " +
                    std::to_string(j->limits->upper) + " (a revolute joint needs limits; use type continuous otherwise)");
      out.q_min = j->limits->lower;
      out.q_max = j->limits->upper;
    }
    if (!(j->limits->velocity > 0)) throw Error(jw + ": velocity limit must be positive");
    if (!(j->limits->effort > 0)) throw Error(jw + ": effort limit must be positive");
    out.qd_max = j->limits->velocity;
    out.tau_max = j->limits->effort;
    auto pick = [&](const std::map<std::string, double>& map, double fallback, const char* what) {
      const auto it = map.find(j->name);
      const double v = it == map.end() ? fallback : it->second;
      if (!(v > 0 && std::isfinite(v))) throw Error(jw + ": " + what + " limit must be positive");
      return v;
    };
    out.qdd_max = pick(options.acceleration_limits, options.default_acceleration, "acceleration");
    out.qddd_max = pick(options.jerk_limits, options.default_jerk, "jerk");
    if (j->dynamics) {
      out.damping = j->dynamics->damping;
      out.friction = j->dynamics->friction;
    }
    placement[j->child_link_name] = {i, Eigen::Isometry3d::Identity()};
    ++i;
  }
  for (const auto& [name, value] : options.fixed_joint_positions)
    if (chain_joints.count(name) || !urdf->getJoint(name))
      throw Error(who + ": fixed_joint_positions names '" + name + "', which is not a joint off the chain");

  // Position of a movable joint off the chain.
  std::function<double(const urdf::JointConstSharedPtr&, int)> joint_value = [&](const urdf::JointConstSharedPtr& j,
                                                                                 int depth) -> double {
    const auto given = options.fixed_joint_positions.find(j->name);
    if (given != options.fixed_joint_positions.end()) return given->second;
    if (j->mimic && depth < 16) {
      const urdf::JointConstSharedPtr leader = urdf->getJoint(j->mimic->joint_name);
      if (!leader) throw Error(who + ": joint '" + j->name + "' mimics unknown joint '" + j->mimic->joint_name + "'");
      if (chain_joints.count(leader->name))
        throw Error(who + ": joint '" + j->name + "' off the chain mimics chain joint '" + leader->name + "'");
      return j->mimic->multiplier * joint_value(leader, depth + 1) + j->mimic->offset;
    }
    double v = 0.0;
    if (j->limits && j->type != urdf::Joint::CONTINUOUS) v = std::min(std::max(v, j->limits->lower), j->limits->upper);
    return v;
  };

  // Everything below the base that is off the chain, attached to its chain ancestor.
  std::vector<std::string> order{base_link};  // every placed link, parents first
  std::function<void(const urdf::LinkConstSharedPtr&)> visit = [&](const urdf::LinkConstSharedPtr& link) {
    for (const auto& j : link->child_joints) {
      if (!placement.count(j->child_link_name)) {
        if (j->type == urdf::Joint::FLOATING || j->type == urdf::Joint::PLANAR)
          throw Error(who + ": joint '" + j->name + "' (floating/planar) cannot be folded into the model");
        Eigen::Isometry3d X = placement.at(link->name).X_owner_link * internal::to_isometry(j->parent_to_joint_origin_transform);
        if (j->type != urdf::Joint::FIXED) {
          const double v = joint_value(j, 0);
          const Eigen::Vector3d axis = Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z).normalized();
          if (j->type == urdf::Joint::PRISMATIC) {
            X.translate(axis * v);
          } else {
            X.rotate(Eigen::AngleAxisd(v, axis));
          }
        }
        placement[j->child_link_name] = {placement.at(link->name).owner, X};
      }
      order.push_back(j->child_link_name);
      visit(urdf->getLink(j->child_link_name));
    }
  };
  visit(urdf->getLink(base_link));

  // Frames and inertias.
  for (const std::string& name : order) {
    const internal::LinkPlacement& pl = placement.at(name);
    m.frames.push_back(Frame{name, pl.owner, pl.X_owner_link});
    const urdf::LinkConstSharedPtr link = urdf->getLink(name);
    if (!link->inertial) continue;
    const urdf::Inertial& I = *link->inertial;
    const std::string lw = who + ": link '" + name + "'";
    if (!(I.mass >= 0) || !std::isfinite(I.mass)) throw Error(lw + ": mass must be >= 0");
    Eigen::Matrix3d T;
    T << I.ixx, I.ixy, I.ixz, I.ixy, I.iyy, I.iyz, I.ixz, I.iyz, I.izz;
    if (!T.allFinite()) throw Error(lw + ": inertia is not finite");
    const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(T).eigenvalues();
    const bool massless = I.mass == 0.0 && T.isZero(0.0);
    if (!massless && !(ev.minCoeff() > 0)) throw Error(lw + ": inertia tensor is not positive definite");
    if (!massless && !(ev[0] + ev[1] >= ev[2] * (1 - 1e-9)))
      throw Error(lw + ": inertia tensor violates the triangle inequality (not a physical body)");
    const Eigen::Isometry3d X_link_inertial = internal::to_isometry(I.origin);
    Inertia in;
    in.mass = I.mass;
    in.com = X_link_inertial.translation();
    in.I_com = X_link_inertial.linear() * T * X_link_inertial.linear().transpose();
    Inertia& target = pl.owner < 0 ? m.base_inertia : m.joints[pl.owner].inertia;
    target = target.merged(in, pl.X_owner_link);
  }

  // Collision spheres.
  auto add_sphere = [&](const std::string& link, const Eigen::Vector3d& c, double r) {
    const internal::LinkPlacement& pl = placement.at(link);
    m.spheres.push_back(CollisionSphere{pl.owner, pl.X_owner_link * c, r});
  };
  // The sphere count bounds every later cost: a shape is refused before it is covered when it would
  // take the model past options.max_spheres (the count is estimated in doubles: no overflow).
  auto check_count = [&](const std::string& link, double count, const char* shape) {
    const double room = static_cast<double>(options.max_spheres) - static_cast<double>(m.spheres.size());
    if (!(count <= room))
      throw Error(who + ": link '" + link + "': its collision " + shape + " would need " +
                  (std::isfinite(count) ? std::to_string(static_cast<long long>(std::min(count, 1e18))) : std::string("unboundedly many")) +
                  " spheres, more than the model's limit of " + std::to_string(options.max_spheres) +
                  " allows (UrdfOptions::max_spheres; or give a sphere file)");
  };
  if (!options.spheres_file.empty()) {
    for (const NamedSphere& s : read_sphere_file(options.spheres_file)) {
      check_count(s.link, 1, "sphere (from the sphere file)");
      if (!placement.count(s.link))
        throw Error("sphere file '" + options.spheres_file + "': unknown link '" + s.link + "' (not below '" + base_link + "')");
      add_sphere(s.link, s.center, s.radius);
    }
  } else {
    for (const std::string& name : order) {
      const urdf::LinkConstSharedPtr link = urdf->getLink(name);
      for (const auto& col : link->collision_array) {
        if (!col || !col->geometry) continue;
        const Eigen::Isometry3d X = internal::to_isometry(col->origin);
        std::vector<Sphere> cover;
        switch (col->geometry->type) {
          case urdf::Geometry::SPHERE:
            cover.emplace_back(Eigen::Vector3d::Zero(), static_cast<const urdf::Sphere&>(*col->geometry).radius);
            break;
          case urdf::Geometry::CYLINDER: {
            const auto& c = static_cast<const urdf::Cylinder&>(*col->geometry);
            check_count(name, std::max(1.0, std::ceil(c.length / c.radius) + 1), "cylinder");
            cover = cover_cylinder(c.radius, c.length);
            break;
          }
          case urdf::Geometry::BOX: {
            const auto& b = static_cast<const urdf::Box&>(*col->geometry);
            const Eigen::Vector3d size(b.dim.x, b.dim.y, b.dim.z);
            const double a = std::max(size.minCoeff(), 1e-6);
            double count = 1;
            for (int k = 0; k < 3; ++k) count *= std::max(1.0, std::ceil(size[k] / a - 1e-9));
            check_count(name, count, "box");
            cover = cover_box(size);
            break;
          }
          case urdf::Geometry::MESH: {
            const auto& mesh = static_cast<const urdf::Mesh&>(*col->geometry);
            const std::string file = internal::resolve_mesh(mesh.filename, path);
            if (file.empty()) {
              if (options.ignore_missing_meshes) continue;
              throw Error(who + ": link '" + name + "': mesh '" + mesh.filename +
                          "' not found next to the URDF (give a sphere file, or set ignore_missing_meshes)");
            }
            Eigen::Matrix3Xd v = read_stl_vertices(file);
            v = Eigen::Vector3d(mesh.scale.x, mesh.scale.y, mesh.scale.z).asDiagonal() * v;
            cover = cover_points(v);
            break;
          }
        }
        check_count(name, static_cast<double>(cover.size()), "shape");
        for (const Sphere& s : cover) add_sphere(name, X * s.first, s.second);
      }
    }
  }
  std::stable_sort(m.spheres.begin(), m.spheres.end(),
                   [](const CollisionSphere& a, const CollisionSphere& b) { return a.link < b.link; });
  return m;
}


}  // namespace internal

FABRICS_COMPILED int urdf_chain_dof(const std::string& path, const std::string& base_link, const std::string& tip_link) {
  internal::UrdfChain parsed;
  internal::parse_urdf_chain(path, base_link, tip_link, "urdf_chain_dof('" + path + "')", parsed);
  return parsed.movable;
}

}  // namespace fabrics
