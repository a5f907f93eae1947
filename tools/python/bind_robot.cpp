// Python bindings: robot models (bundled and from URDF), kinematics, inverse kinematics, the world
// and its obstacles, collision checks.
#include "bindings.hpp"

#include <fabrics/robot/ik.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/urdf.hpp>
#include <fabrics/robots/registry.hpp>
#include <fabrics/world/collision.hpp>
#include <fabrics/world/world.hpp>

#include <pybind11/functional.h>

namespace fabrics::python {
namespace {

/// A forward-kinematics pass of a model and its results (KinematicsData with the model beside it).
template <int N>
struct Kinematics {
  explicit Kinematics(const RobotModel<N>& m) : model(&m), data(m) { update(m.q_neutral, Vec<N>::Zero(), false); }
  void update(const Vec<N>& q, const Vec<N>& qd, bool with_velocity) {
    if (!q.allFinite()) throw Error("Kinematics.update: q is not finite");
    if (with_velocity) {
      if (!qd.allFinite()) throw Error("Kinematics.update: qd is not finite");
      forward_kinematics(*model, data, q, qd);
      sphere_kinematics(*model, data);
      sphere_jdot_qdot(*model, data);
    } else {
      forward_kinematics(*model, data, q);
      sphere_kinematics(*model, data);
    }
    has_velocity = with_velocity;
  }
  const RobotModel<N>* model;
  KinematicsData<N> data;
  bool has_velocity = false;
};

template <int N>
void bind_dof(py::module_& m) {
  using Model = RobotModel<N>;
  const std::string model_name = dof_name("RobotModel", N);
  py::class_<Model> model(m, model_name.c_str(),
                          ("A serial manipulator with " + std::to_string(N) +
                           " joints: joints, limits, inertias, named frames, collision spheres, self-collision pairs "
                           "(C++ fabrics::RobotModel<" + std::to_string(N) + ">). SI units; frames follow URDF.")
                              .c_str());
  model.def_property_readonly("dof", [](const Model&) { return N; }, "Number of joints.")
      .def_readwrite("name", &Model::name, "Robot name.")
      .def_readonly("base_link", &Model::base_link, "Name of the base (root) link.")
      .def_property_readonly("joint_names", [](const Model& r) { return std::vector<std::string>(r.joint_names.begin(), r.joint_names.end()); },
                             "Joint names, in chain order.")
      .def_property_readonly("link_names", [](const Model& r) { return std::vector<std::string>(r.link_names.begin(), r.link_names.end()); },
                             "Name of the link each joint moves.")
      .def_property_readonly("frame_names", [](const Model& r) {
        std::vector<std::string> n;
        for (const Frame& f : r.frames) n.push_back(f.name);
        return n;
      }, "Every named frame (links and the fixed children folded into them); index = frame index.")
      .def_readonly("tip_frame", &Model::tip_frame, "Index of the end-effector (tip) frame in frame_names.")
      .def_property_readonly("sphere_links", [](const Model& r) {
        py::array_t<int> a(static_cast<py::ssize_t>(r.spheres.size()));
        for (std::size_t s = 0; s < r.spheres.size(); ++s) a.mutable_data()[s] = r.spheres[s].link;
        return a;
      }, "Link of each collision sphere (-1: the base), shape (S,).")
      .def_property_readonly("sphere_centers", [](const Model& r) {
        Eigen::Matrix<double, Eigen::Dynamic, 3> c(r.spheres.size(), 3);
        for (std::size_t s = 0; s < r.spheres.size(); ++s) c.row(static_cast<Eigen::Index>(s)) = r.spheres[s].center.transpose();
        return to_numpy(c);
      }, "Sphere centres in their link frames (m), shape (S, 3).")
      .def_property_readonly("sphere_radii", [](const Model& r) {
        Eigen::VectorXd v(r.spheres.size());
        for (std::size_t s = 0; s < r.spheres.size(); ++s) v[static_cast<Eigen::Index>(s)] = r.spheres[s].radius;
        return to_numpy(v);
      }, "Sphere radii (m), shape (S,).")
      .def_property_readonly("self_pairs", [](const Model& r) {
        py::array_t<int> a({static_cast<py::ssize_t>(r.self_pairs.size()), py::ssize_t{2}});
        for (std::size_t k = 0; k < r.self_pairs.size(); ++k)
          a.mutable_data()[2 * k] = r.self_pairs[k].first, a.mutable_data()[2 * k + 1] = r.self_pairs[k].second;
        return a;
      }, "Sphere index pairs checked for self-collision, shape (P, 2).")
      .def("frame_index", &Model::frame_index, py::arg("frame_name"), "Index of the frame called frame_name (raises fabrics.Error if absent).")
      .def("link_index", &Model::link_index, py::arg("link_name"), "Index of the link called link_name (-1 for the base).")
      .def("joint_index", &Model::joint_index, py::arg("joint_name"), "Index of the joint called joint_name.")
      .def("configuration_at", [](const Model& r, py::handle u) { return to_numpy(r.configuration_at(vector<N>(u, "configuration_at: u"))); },
           py::arg("u"), "The configuration at fraction u[j] in [0, 1] of every joint's range (continuous joints: [-pi, pi]).")
      .def("validate", &Model::validate, "Checks the model's consistency (raises fabrics.Error naming the joint, link or field).")
      .def("copy", [](const Model& r) { return r; }, "An independent copy.")
      .def("__repr__", [](const Model& r) {
        return "<fabrics." + dof_name("RobotModel", N) + " '" + r.name + "': " + std::to_string(N) + " joints, " +
               std::to_string(r.spheres.size()) + " spheres, " + std::to_string(r.self_pairs.size()) + " self pairs>";
      });
  vector_property(model, "q_min", &Model::q_min, "Lower position limits (rad or m; -inf for continuous joints), shape (N,).");
  vector_property(model, "q_max", &Model::q_max, "Upper position limits (rad or m), shape (N,).");
  vector_property(model, "qd_max", &Model::qd_max, "Velocity limits (rad/s or m/s), shape (N,).");
  vector_property(model, "qdd_max", &Model::qdd_max, "Acceleration limits (rad/s^2), shape (N,).");
  vector_property(model, "qddd_max", &Model::qddd_max, "Jerk limits (rad/s^3), shape (N,).");
  vector_property(model, "tau_max", &Model::tau_max, "Effort limits (N m or N), shape (N,).");
  vector_property(model, "damping", &Model::damping, "Viscous joint damping (N m s/rad), for the simulator, shape (N,).");
  vector_property(model, "friction", &Model::friction, "Coulomb joint friction (N m), for the simulator, shape (N,).");
  vector_property(model, "q_neutral", &Model::q_neutral, "A comfortable, collision-free configuration ('ready'), shape (N,).");
  model.def_property(
      "gravity", [](const Model& r) { return to_numpy(r.gravity); },
      [model_name](Model& r, py::handle g) { r.gravity = vector<3>(g, model_name + ".gravity"); }, "Gravity in the base frame (m/s^2), shape (3,).");

  using Kin = Kinematics<N>;
  py::class_<Kin>(m, dof_name("Kinematics", N).c_str(),
                  "One forward-kinematics pass of a model: link and frame poses, geometric Jacobians [linear; angular] "
                  "in the base frame, collision-sphere centres and their Jacobians. Keeps the model alive.")
      .def(py::init<const Model&>(), py::arg("model"), py::keep_alive<1, 2>(), "Kinematics of model, at its q_neutral.")
      .def(
          "update",
          [](Kin& k, py::handle q, py::handle qd) {
            const Vec<N> qv = vector<N>(q, "Kinematics.update: q");
            const bool vel = !qd.is_none();
            k.update(qv, vel ? vector<N>(qd, "Kinematics.update: qd") : Vec<N>::Zero(), vel);
          },
          py::arg("q"), py::arg("qd") = py::none(),
          "Runs the pass at q (and, with qd, the velocity pass: sphere_jdot_qdot becomes available).")
      .def_property_readonly("q", [](const Kin& k) { return to_numpy(k.data.q); }, "Configuration of the last pass.")
      .def("frame_pose", [](const Kin& k, py::handle f) { return to_numpy(frame_pose(*k.model, k.data, frame_arg(*k.model, f))); },
           py::arg("frame") = py::none(), "4x4 pose of a frame (name, index, or None: the tip) in the base frame.")
      .def("frame_jacobian", [](const Kin& k, py::handle f) { return to_numpy(frame_jacobian(*k.model, k.data, frame_arg(*k.model, f))); },
           py::arg("frame") = py::none(), "6xN geometric Jacobian [linear; angular] of a frame's origin, base frame.")
      .def("link_pose", [](const Kin& k, int i) {
        if (i < -1 || i >= N) throw Error("Kinematics.link_pose: no link " + std::to_string(i));
        return to_numpy(i < 0 ? Eigen::Isometry3d::Identity() : k.data.X_BL[static_cast<std::size_t>(i)]);
      }, py::arg("link"), "4x4 pose of link i (-1: the base) in the base frame.")
      .def_property_readonly("sphere_centers", [](const Kin& k) { return to_numpy(k.data.sphere_centers); },
                             "Collision-sphere centres in the base frame (m), shape (S, 3).")
      .def("sphere_jacobian", [](const Kin& k, int s) {
        if (s < 0 || s >= static_cast<int>(k.model->spheres.size())) throw Error("Kinematics.sphere_jacobian: no sphere " + std::to_string(s));
        return to_numpy(k.data.sphere_jacobian(s));
      }, py::arg("sphere"), "3xN Jacobian of sphere s's centre.")
      .def_property_readonly("sphere_jdot_qdot", [](const Kin& k) {
        if (!k.has_velocity) throw Error("Kinematics.sphere_jdot_qdot: the last update had no qd");
        return to_numpy(k.data.sphere_jdot_qdot);
      }, "J-dot q-dot of every sphere centre (m/s^2), shape (S, 3); needs update(q, qd).");

  m.def("Kinematics", [](const Model& r) { return Kin(r); }, py::arg("model"), py::keep_alive<0, 1>(),
        "Kinematics of a RobotModel6 or RobotModel7 (a Kinematics6 or Kinematics7).");
  m.def(
      "frame_pose", [](const Model& r, py::handle q, py::handle f) {
        KinematicsData<N> kin(r);  // the frames only: no sphere pass
        forward_kinematics(r, kin, vector<N>(q, "frame_pose: q"));
        return to_numpy(frame_pose(r, kin, frame_arg(r, f)));
      },
      py::arg("model"), py::arg("q"), py::arg("frame") = py::none(), "4x4 pose of a frame (None: the tip) at q, base frame.");
  m.def(
      "frame_jacobian", [](const Model& r, py::handle q, py::handle f) {
        KinematicsData<N> kin(r);  // the frames only: no sphere pass
        forward_kinematics(r, kin, vector<N>(q, "frame_jacobian: q"));
        return to_numpy(frame_jacobian(r, kin, frame_arg(r, f)));
      },
      py::arg("model"), py::arg("q"), py::arg("frame") = py::none(), "6xN geometric Jacobian [linear; angular] of a frame at q.");

  py::class_<IkResult<N>>(m, dof_name("IkResult", N).c_str(), "Outcome of solve_ik.")
      .def_readonly("success", &IkResult<N>::success, "A configuration within the tolerances (and accepted) was found.")
      .def_property_readonly("q", [](const IkResult<N>& r) { return to_numpy(r.q); }, "The solution, or the best attempt.")
      .def_readonly("position_error", &IkResult<N>::position_error, "Position error (m).")
      .def_readonly("orientation_error", &IkResult<N>::orientation_error, "Orientation error (rad).")
      .def_readonly("starts", &IkResult<N>::starts, "Starts tried (seed included).")
      .def("__repr__", [](const IkResult<N>& r) {
        return std::string("<fabrics.IkResult success=") + (r.success ? "True" : "False") + " position_error=" + std::to_string(r.position_error) + ">";
      });
  m.def(
      "solve_ik",
      [](const Model& r, py::handle goal, py::handle seed, py::handle f, const IkOptions& o, std::function<bool(py::array_t<double>)> accept) {
        const Eigen::Isometry3d X = pose(goal, "solve_ik: goal");
        const Vec<N> q0 = vector<N>(seed, "solve_ik: q_seed");
        const int frame = frame_arg(r, f);
        if (!accept) {
          py::gil_scoped_release nogil;
          return solve_ik(r, frame, X, q0, o);
        }
        return solve_ik(r, frame, X, q0, o, [&](const Vec<N>& q) { return accept(to_numpy(q)); });
      },
      py::arg("model"), py::arg("goal"), py::arg("q_seed"), py::arg("frame") = py::none(), py::arg("options") = IkOptions{},
      py::arg("accept") = nullptr,
      "Inverse kinematics of a frame (None: the tip) for a 4x4 goal pose, seeded at q_seed, then random restarts "
      "(seeded by options.seed); accept(q) may reject solutions. Releases the GIL when there is no accept callback.");

  using Checker = CollisionChecker<N>;
  py::class_<Checker>(m, dof_name("CollisionChecker", N).c_str(),
                      "FCL-backed contact checks of a model's collision spheres against a World and against each other "
                      "(the checks the evaluator counts as collisions).")
      .def(py::init<const Model&>(), py::arg("model"), py::keep_alive<1, 2>())
      .def("check", [](const Checker& c, const Kin& k, const World& w) { return c.check(k.data, w); }, py::arg("kinematics"), py::arg("world"),
           "World and self contacts of the spheres placed by kinematics.")
      .def("check_configuration", [](const Checker& c, const Model& r, py::handle q, const World& w) {
        Kin k(r);
        k.update(vector<N>(q, "check_configuration: q"), Vec<N>::Zero(), false);
        return c.check(k.data, w);
      }, py::arg("model"), py::arg("q"), py::arg("world"), "World and self contacts at configuration q.");
  m.def("CollisionChecker", [](const Model& r) { return std::make_unique<Checker>(r); }, py::arg("model"), py::keep_alive<0, 1>(),
        "A CollisionChecker6 or CollisionChecker7 for model.");
}

}  // namespace

void bind_robot(py::module_& m) {
  py::class_<IkOptions>(m, "IkOptions", "Settings of solve_ik (damped least squares with random restarts).")
      .def(py::init<>())
      .def_readwrite("position_tolerance", &IkOptions::position_tolerance, "Position tolerance (m).")
      .def_readwrite("orientation_tolerance", &IkOptions::orientation_tolerance, "Orientation tolerance (rad).")
      .def_readwrite("max_iterations", &IkOptions::max_iterations, "Iterations per start.")
      .def_readwrite("restarts", &IkOptions::restarts, "Random restarts after the seed.")
      .def_readwrite("solutions", &IkOptions::solutions, "Accepted solutions to collect before picking the one nearest the seed.")
      .def_readwrite("damping", &IkOptions::damping, "Damping of the least-squares step.")
      .def_readwrite("max_step", &IkOptions::max_step, "Largest joint step per iteration (rad).")
      .def_readwrite("limit_margin", &IkOptions::limit_margin, "Margin kept from the joint limits (rad).")
      .def_readwrite("orientation_weight", &IkOptions::orientation_weight, "Weight of the orientation error (m/rad).")
      .def_readwrite("seed", &IkOptions::seed, "Seed of the restarts' generator.");

  py::enum_<ShapeType>(m, "ShapeType", "Kind of an obstacle primitive.")
      .value("box", ShapeType::kBox)
      .value("sphere", ShapeType::kSphere)
      .value("cylinder", ShapeType::kCylinder)
      .value("capsule", ShapeType::kCapsule);

  py::class_<Obstacle> obstacle(m, "Obstacle",
                                "A primitive obstacle (box, sphere, cylinder or capsule) with a pose and a constant twist. "
                                "Build one with Obstacle.box / sphere / cylinder / capsule.");
  obstacle.def_static("box", [](py::handle size, py::handle X) { return Obstacle::box(vector<3>(size, "Obstacle.box: size"), pose(X, "Obstacle.box: pose")); },
                      py::arg("size"), py::arg("pose"), "Box of full side lengths size (m), 4x4 pose in the world.")
      .def_static("sphere", [](double r, py::handle c) { return Obstacle::sphere(r, vector<3>(c, "Obstacle.sphere: center")); }, py::arg("radius"),
                  py::arg("center"), "Sphere of radius (m) at center (m).")
      .def_static("cylinder", [](double r, double l, py::handle X) { return Obstacle::cylinder(r, l, pose(X, "Obstacle.cylinder: pose")); },
                  py::arg("radius"), py::arg("length"), py::arg("pose"), "Cylinder of radius and full length along its z axis (m).")
      .def_static("capsule", [](double r, double l, py::handle X) { return Obstacle::capsule(r, l, pose(X, "Obstacle.capsule: pose")); },
                  py::arg("radius"), py::arg("length"), py::arg("pose"), "Capsule: a segment of length along z, swept by radius (m).")
      .def_readwrite("type", &Obstacle::type, "Primitive kind (ShapeType).")
      .def_readwrite("radius", &Obstacle::radius, "Sphere, cylinder or capsule radius (m).")
      .def_readwrite("length", &Obstacle::length, "Cylinder or capsule length along z (m).")
      .def_property("pose", [](const Obstacle& o) { return to_numpy(o.X_WO); }, [](Obstacle& o, py::handle X) { o.X_WO = pose(X, "Obstacle.pose"); },
                    "4x4 pose in the world (the robot's base frame).")
      .def("signed_distance", [](const Obstacle& o, py::handle p) { return o.signed_distance(vector<3>(p, "Obstacle.signed_distance: p")); },
           py::arg("p"), "Signed distance from world point p (m, < 0 inside).")
      .def("validate", [](const Obstacle& o) { o.validate("Obstacle"); }, "Raises fabrics.Error naming the field that is invalid.")
      .def("__repr__", [](const Obstacle& o) {
        static const char* names[] = {"box", "sphere", "cylinder", "capsule"};
        const Eigen::Vector3d p = o.X_WO.translation();
        return std::string("<fabrics.Obstacle ") + names[static_cast<int>(o.type)] + " at (" + std::to_string(p.x()) + ", " +
               std::to_string(p.y()) + ", " + std::to_string(p.z()) + ")>";
      });
  vector_property(obstacle, "size", &Obstacle::size, "Box side lengths (m), shape (3,).");
  vector_property(obstacle, "velocity", &Obstacle::v_WO, "Linear velocity of the obstacle's origin (m/s), shape (3,).");
  vector_property(obstacle, "angular_velocity", &Obstacle::w_WO, "Angular velocity (rad/s), shape (3,).");
  obstacle.def_readwrite("allowed_contact", &Obstacle::allowed_contact,
                         "Bit mask of the links that may touch it (bit k+1: link k, bit 0: the base; 0xffffffff: every link).")
      .def("allow_contact", &Obstacle::allow_contact, py::arg("link"), "Allows link (-1: the base) to touch this obstacle.")
      .def("allows_contact", &Obstacle::allows_contact, py::arg("link"), "Whether link (-1: the base) may touch it.");

  py::class_<World>(m, "World",
                    "The obstacles around the robot (static or moving with constant twists) and a clock. A controller or "
                    "simulator given a World references it: obstacles added or moved later are seen by their next steps.")
      .def(py::init<>())
      .def("add", &World::add, py::arg("obstacle"), "Adds a copy of obstacle (validated) and returns its index.")
      .def("clear", &World::clear, "Removes every obstacle (keeps the clock).")
      .def("__len__", &World::size)
      .def("__getitem__", [](World& w, int i) { return w.obstacle(i < 0 ? i + w.size() : i); }, py::arg("index"), "A copy of obstacle i.")
      .def("__setitem__", [](World& w, int i, const Obstacle& o) {
        const int k = i < 0 ? i + w.size() : i;
        o.validate("World: obstacle " + std::to_string(k));
        w.obstacle(k) = o;
      }, py::arg("index"), py::arg("obstacle"), "Replaces obstacle i (validated).")
      .def_property_readonly("obstacles", [](const World& w) { return w.obstacles(); }, "Copies of the obstacles.")
      .def("advance", &World::advance, py::arg("dt"), "Advances time by dt (s): moving obstacles follow their twists.")
      .def_property_readonly("time", &World::time, "World time (s).")
      .def("has_moving", &World::has_moving, "True when some obstacle moves.")
      .def("distance", [](const World& w, py::handle p) { return w.distance(vector<3>(p, "World.distance: p")); }, py::arg("p"),
           "Signed distance from world point p to the nearest obstacle (inf when empty).")
      .def("__repr__", [](const World& w) { return "<fabrics.World: " + std::to_string(w.size()) + " obstacles, t = " + std::to_string(w.time()) + " s>"; });

  py::class_<CollisionReport>(m, "CollisionReport", "What a collision check found.")
      .def_readonly("world_contacts", &CollisionReport::world_contacts, "Sphere-obstacle pairs in contact.")
      .def_readonly("self_contacts", &CollisionReport::self_contacts, "Self-collision sphere pairs in contact.")
      .def_readonly("first_sphere", &CollisionReport::first_sphere, "A colliding sphere (world), -1 if none.")
      .def_readonly("first_obstacle", &CollisionReport::first_obstacle, "The obstacle it touches.")
      .def("any", &CollisionReport::any, "Any contact at all.")
      .def("__bool__", &CollisionReport::any);

  bind_dof<6>(m);
  bind_dof<7>(m);

  py::module_ robots = m.def_submodule("robots", "The bundled robot models.");
  robots.def("panda", [] { return robots::panda(); }, "The Franka Emika Panda (7 joints, tip frame panda_hand).");
  robots.def("ur5e", [] { return robots::ur5e(); }, "The Universal Robots UR5e (6 joints, tip frame tool0).");
  robots.def("names", [] {
    std::vector<std::string> n;
    for (const RobotEntry& e : robot_registry()) n.emplace_back(e.name);
    return n;
  }, "Names of the bundled robots.");
  robots.def("get", [](const std::string& name) -> py::object {
    return with_robot(name, [](auto model) { return py::cast(std::move(model)); });
  }, py::arg("name"), "The bundled robot called name (raises fabrics.Error listing the bundled ones for another name).");

  m.def(
      "load_urdf",
      [](const std::string& path, const std::string& base, const std::string& tip, py::object dof, const std::string& spheres_file,
         const std::map<std::string, double>& fixed, const std::map<std::string, double>& acc, const std::map<std::string, double>& jerk,
         double default_acceleration, double default_jerk, py::object gravity) -> py::object {
        UrdfOptions o;
        o.spheres_file = spheres_file;
        o.fixed_joint_positions = fixed;
        o.acceleration_limits = acc;
        o.jerk_limits = jerk;
        o.default_acceleration = default_acceleration;
        o.default_jerk = default_jerk;
        if (!gravity.is_none()) o.gravity = vector<3>(gravity, "load_urdf: gravity");
        int n = 0;
        {
          py::gil_scoped_release nogil;
          n = urdf_chain_dof(path, base, tip);
        }
        const int want = dof.is_none() ? n : dof.cast<int>();
        if (want != n)
          throw Error("load_urdf('" + path + "'): the chain " + base + " -> " + tip + " has " + std::to_string(n) + " movable joints, dof=" +
                      std::to_string(want) + " was asked for");
        if (n == 7) {
          RobotModel<7> r;
          {
            py::gil_scoped_release nogil;
            r = load_urdf<7>(path, base, tip, o);
          }
          return py::cast(std::move(r));
        }
        if (n == 6) {
          RobotModel<6> r;
          {
            py::gil_scoped_release nogil;
            r = load_urdf<6>(path, base, tip, o);
          }
          return py::cast(std::move(r));
        }
        throw Error("load_urdf('" + path + "'): the chain " + base + " -> " + tip + " has " + std::to_string(n) +
                    " movable joints; this module is built for 6 and 7");
      },
      py::arg("path"), py::arg("base_link"), py::arg("tip_link"), py::arg("dof") = py::none(), py::arg("spheres_file") = "",
      py::arg("fixed_joint_positions") = std::map<std::string, double>{}, py::arg("acceleration_limits") = std::map<std::string, double>{},
      py::arg("jerk_limits") = std::map<std::string, double>{}, py::arg("default_acceleration") = 10.0, py::arg("default_jerk") = 5000.0,
      py::arg("gravity") = py::none(),
      "Loads the chain base_link -> tip_link of a URDF as a RobotModel6 or RobotModel7 (dof: 6, 7, or None for the chain's own). "
      "Raises fabrics.Error naming the file and the joint or link at fault.");
}

}  // namespace fabrics::python
