// Bundled models and the URDF loader: agreement of robots::panda() with its URDF, the UR5 URDF,
// every load_urdf error, named frames, kinematics and dynamics of the bundled models.
#include "robot_common.hpp"

#include <fabrics/robot/urdf.hpp>
#include <fabrics/robots/registry.hpp>
#include <fabrics/robots/robots.hpp>

#include <catch2/catch.hpp>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>

using namespace fabrics;
using namespace fabrics::test;

namespace {

const std::string kData = FABRICS_SHARED_DATA;
const std::string kPandaUrdf = kData + "/robots/panda/franka_ros/panda_franka_ros_gaz_inertials.urdf";
const std::string kPandaSpheres = kData + "/robots/panda/robofin/franka_spheres_robofin.yaml";

RobotModel<7> panda_from_urdf() {
  UrdfOptions o;
  o.spheres_file = kPandaSpheres;
  o.fixed_joint_positions["panda_finger_joint1"] = 0.04;
  const double acc[7] = {15, 7.5, 10, 12.5, 15, 20, 20}, jerk[7] = {7500, 3750, 5000, 6250, 7500, 10000, 10000};
  for (int i = 0; i < 7; ++i) {
    o.acceleration_limits["panda_joint" + std::to_string(i + 1)] = acc[i];
    o.jerk_limits["panda_joint" + std::to_string(i + 1)] = jerk[i];
  }
  return load_urdf<7>(kPandaUrdf, "panda_link0", "panda_hand", o);
}

/// A temporary URDF file holding \p xml; removed on destruction.
struct TempUrdf {
  std::string path;
  explicit TempUrdf(const std::string& xml, const std::string& name = "fabrics_test.urdf") : path("/tmp/" + name) {
    std::ofstream(path) << xml;
  }
  ~TempUrdf() { std::remove(path.c_str()); }
};

std::string two_link_urdf(const std::string& joint2_type = "revolute", const std::string& limit2 =
                              "<limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/>",
                          const std::string& inertia2 = "ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"") {
  return R"(<robot name="two">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
     <collision><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision></link>
  <link name="b"><inertial><mass value="1"/><inertia )" + inertia2 + R"(/></inertial>
     <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><box size="0.1 0.1 0.2"/></geometry></collision></link>
  <link name="tip"><collision><geometry><sphere radius="0.03"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
     <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="j2" type=")" + joint2_type + R"("><parent link="a"/><child link="b"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>)" +
         limit2 + R"(</joint>
  <joint name="jt" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0 0 0.2"/></joint>
</robot>)";
}

/// ee_jacobian against central differences of ee_pose, one joint at a time.
template <int N>
void check_ee_jacobian_fd(const RobotModel<N>& model, const Vec<N>& q) {
  const Mat<6, N> J = ee_jacobian(model, q);
  for (int j = 0; j < N; ++j) {
    Vec<N> e = Vec<N>::Zero();
    e[j] = kFdStep;
    const Eigen::Isometry3d Xp = ee_pose(model, Vec<N>(q + e)), Xm = ee_pose(model, Vec<N>(q - e));
    CHECK(rel_err(Eigen::Vector3d((Xp.translation() - Xm.translation()) / (2 * kFdStep)),
                  Eigen::Vector3d(J.template block<3, 1>(0, j))) < 1e-7);
    const Eigen::AngleAxisd aa(Xp.linear() * Xm.linear().transpose());
    CHECK(rel_err(Eigen::Vector3d(aa.angle() * aa.axis() / (2 * kFdStep)), Eigen::Vector3d(J.template block<3, 1>(3, j))) < 1e-7);
  }
}

}  // namespace

TEST_CASE("robots::panda() agrees with loading its URDF", "[robot][urdf][panda][data]") {
  const RobotModel<7> bundled = robots::panda();
  const RobotModel<7> loaded = panda_from_urdf();
  Rng rng(301);
  DynamicsData<7> db(bundled), dl(loaded);
  for (int trial = 0; trial < 20; ++trial) {
    Vec<7> q;
    for (int i = 0; i < 7; ++i) q[i] = uniform(rng, bundled.q_min[i], bundled.q_max[i]);
    const Vec<7> qd = random_mat<7, 1>(rng), qdd = random_mat<7, 1>(rng);
    for (const char* f : {"panda_link8", "panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_link3"})
      CHECK((frame_pose(bundled, q, f).matrix() - frame_pose(loaded, q, f).matrix()).norm() < 1e-12);
    CHECK(rel_err(rnea(bundled, db, q, qd, qdd), rnea(loaded, dl, q, qd, qdd)) < 1e-9);
    CHECK(rel_err(crba(bundled, db, q), crba(loaded, dl, q)) < 1e-9);
  }
  CHECK(bundled.spheres.size() == loaded.spheres.size());
  CHECK(bundled.qdd_max == loaded.qdd_max);
  CHECK(bundled.qddd_max == loaded.qddd_max);
}

TEST_CASE("robots::panda(): frames, limits, ready pose", "[robot][panda]") {
  const RobotModel<7> m = robots::panda();
  CHECK(m.frames[m.tip_frame].name == "panda_hand");
  const Eigen::Isometry3d hand = frame_pose(m, m.q_neutral, "panda_hand");
  const Eigen::Isometry3d tcp = frame_pose(m, m.q_neutral, "panda_hand_tcp");
  CHECK(rel_err(tcp.translation(), Eigen::Vector3d(hand * Eigen::Vector3d(0, 0, 0.1034))) < 1e-12);
  // ready pose: the TCP sits ~0.31 m in front of the base at ~0.49 m height, pointing down
  CHECK(tcp.translation().x() == Approx(0.307).margin(2e-3));
  CHECK(tcp.translation().z() == Approx(0.487).margin(2e-3));
  CHECK(tcp.linear().col(2).z() == Approx(-1.0).margin(1e-6));
  CHECK(m.qdd_max[1] == 7.5);
  CHECK(m.qddd_max[6] == 10000.0);
  CHECK(m.q_max[3] == Approx(-0.0698));
  CHECK(m.tau_max[4] == 12.0);
  for (int i = 0; i < 7; ++i) CHECK(m.link_inertias[i].mass > 0);
  // every link, the hand and both fingers carry spheres
  std::set<int> links;
  for (const CollisionSphere& s : m.spheres) links.insert(s.link);
  CHECK(links.size() == 8);  // base + 7 links (hand and fingers are folded into link 7)
  int finger_spheres = 0;
  const Eigen::Isometry3d X7_finger = m.frames[m.frame_index("panda_leftfinger")].X_link_frame;
  for (const CollisionSphere& s : m.spheres)
    if (s.link == 6 && (X7_finger.inverse() * s.center).norm() < 0.06) ++finger_spheres;
  CHECK(finger_spheres >= 2);
  CHECK(!m.self_pairs.empty());
  // gravity holds the arm: g(q) at the ready pose loads joints 2 and 4
  const Vec<7> g = rnea(m, m.q_neutral, Vec<7>::Zero(), Vec<7>::Zero());
  CHECK(std::abs(g[1]) > 1.0);
  CHECK(std::abs(g[3]) > 1.0);
}

TEST_CASE("robots::ur5e(): a 6-DOF model with its published numbers", "[robot][ur5e]") {
  const RobotModel<6> m = robots::ur5e();
  CHECK(m.frames[m.tip_frame].name == "tool0");
  double mass = 0;
  for (const Inertia& in : m.link_inertias) mass += in.mass;
  CHECK(mass == Approx(3.761 + 8.058 + 2.846 + 1.37 + 1.3 + 0.365));
  // at q = 0 the UR arm is stretched along −x of base_link... of the UR 'base' frame: reach 0.425 + 0.3922
  // at q = 0 the arm is stretched: the tool sits 0.425 + 0.3922 m out along x, offset by
  // 0.1333 + 0.0996 m along y (shoulder and wrist offsets) and 0.1625 − 0.0997 m high
  const Eigen::Isometry3d tool = ee_pose(m, Vec<6>::Zero());
  CHECK(std::abs(tool.translation().x()) == Approx(0.8172).margin(1e-6));
  CHECK(std::abs(tool.translation().y()) == Approx(0.2329).margin(1e-4));
  CHECK(tool.translation().z() == Approx(0.1625 - 0.0997).margin(1e-6));
  CHECK(m.tau_max[0] == 150.0);
  CHECK(m.qd_max[5] == Approx(3.141592653589793));
  CHECK(m.spheres.size() > 10);
}

TEST_CASE("the UR5 + Robotiq URDF of the MotionBenchMaker problems loads as 6 DOF", "[robot][urdf][ur5][data]") {
  UrdfOptions o;
  o.ignore_missing_meshes = true;  // the staged copy lacks some meshes
  const RobotModel<6> m = load_urdf<6>(kData + "/robots/ur/vamp_ur5/ur5.urdf", "base_link", "ee_link", o);
  CHECK(m.joint_names[0] == "shoulder_pan_joint");
  CHECK(m.joint_names[5] == "wrist_3_joint");
  CHECK(m.spheres.size() > 5);  // from the collision meshes that are present
  const RobotModel<6> sph = load_urdf<6>(kData + "/robots/ur/vamp_ur5/ur5_spherized.urdf", "base_link", "ee_link");
  CHECK(sph.spheres.size() >= 30);  // its sphere collision shapes
  for (const RobotModel<6>* model : {&m, &sph}) {
    const Mat<6, 6> M = crba(*model, Vec<6>::Constant(0.3));
    CHECK(Eigen::SelfAdjointEigenSolver<Mat<6, 6>>(M).eigenvalues().minCoeff() > 0);
  }
}

TEST_CASE("the robot registry: each entry's factory, DOF, goal frame and keypoint box agree", "[robot][registry]") {
  int sixes = 0, sevens = 0;
  for (const RobotEntry& e : robot_registry()) {
    CAPTURE(e.name);
    REQUIRE(find_robot(e.name) == &e);
    CHECK((e.keypoint_half_extents.array() > 0).all());
    const int dof = with_robot(e.name, [&](const auto& m) {
      m.validate();
      CHECK(m.name == e.name);
      CHECK(m.frame_index(e.goal_frame) >= 0);  // throws on an unknown frame
      return static_cast<int>(m.q_min.size());
    });
    CHECK(dof == e.dof);
    (dof == 6 ? sixes : sevens) += 1;
  }
  CHECK(sixes >= 1);
  CHECK(sevens >= 1);
  CHECK_THROWS_WITH(robot_entry("kuka"), Catch::Contains("unknown robot 'kuka'") && Catch::Contains("panda") && Catch::Contains("ur5e"));
  CHECK(find_robot("kuka") == nullptr);
}

TEST_CASE("urdf_chain_dof on a real URDF: the UR5e description", "[robot][urdf]") {
  const std::string path = std::string(FABRICS_SOURCE_DIR) + "/tools/models/ur5e.urdf";
  CHECK(urdf_chain_dof(path, "base_link", "tool0") == 6);
  CHECK(with_urdf(path, "base_link", "tool0", UrdfOptions{}, [](const auto& m) { return static_cast<int>(m.q_min.size()); }) == 6);
}

TEST_CASE("load_urdf errors name the culprit", "[robot][urdf][errors]") {
  SECTION("missing file") {
    CHECK_THROWS_WITH(load_urdf<2>("/nonexistent/robot.urdf", "base", "tip"), Catch::Contains("/nonexistent/robot.urdf") &&
                                                                                   Catch::Contains("cannot be opened"));
  }
  SECTION("unparsable file") {
    TempUrdf f("<robot name='x'><link name='a'></robot>");
    CHECK_THROWS_WITH(load_urdf<2>(f.path, "base", "tip"), Catch::Contains("not a valid URDF"));
  }
  SECTION("unknown links") {
    TempUrdf f(two_link_urdf());
    CHECK_THROWS_WITH(load_urdf<2>(f.path, "nope", "tip"), Catch::Contains("unknown base link 'nope'"));
    CHECK_THROWS_WITH(load_urdf<2>(f.path, "base", "nope"), Catch::Contains("unknown tip link 'nope'"));
    CHECK_THROWS_WITH(load_urdf<2>(f.path, "tip", "a"), Catch::Contains("is not below base link"));
  }
  SECTION("the DOF is read by value; with_urdf refuses the DOFs it does not instantiate") {
    TempUrdf f(two_link_urdf());
    CHECK(urdf_chain_dof(f.path, "base", "tip") == 2);
    CHECK(urdf_chain_dof(f.path, "base", "a") == 1);
    CHECK_THROWS_WITH(with_urdf(f.path, "base", "tip", UrdfOptions{}, [](const auto&) { return 0; }),
                      Catch::Contains("has 2 movable joints") && Catch::Contains("6 and 7"));
    CHECK_THROWS_WITH(urdf_chain_dof(f.path, "nope", "tip"), Catch::Contains("unknown base link 'nope'"));
  }
  SECTION("a collision shape that would need more spheres than max_spheres is refused, naming its link") {
    std::ifstream in(std::string(FABRICS_SOURCE_DIR) + "/tools/models/ur5e.urdf");
    std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string shape = "<cylinder radius=\"0.06\" length=\"0.12\"/>";
    REQUIRE(xml.find(shape) != std::string::npos);
    xml.replace(xml.find(shape), shape.size(), "<cylinder radius=\"0.06\" length=\"104\"/>");  // a fuzzer's find
    TempUrdf f(xml);
    CHECK_THROWS_WITH(load_urdf<6>(f.path, "base_link", "tool0"),
                      Catch::Contains("link 'shoulder_link'") && Catch::Contains("cylinder") && Catch::Contains("max_spheres"));
    UrdfOptions o;
    o.max_spheres = 4000;
    o.self_pair_samples = 0;
    CHECK(load_urdf<6>(f.path, "base_link", "tool0", o).spheres.size() > 1024);
  }
  SECTION("DOF mismatch says how many were found") {
    TempUrdf f(two_link_urdf());
    CHECK_THROWS_WITH(load_urdf<6>(f.path, "base", "tip"), Catch::Contains("has 2 movable joints") && Catch::Contains("N = 6"));
    const RobotModel<2> ok = load_urdf<2>(f.path, "base", "tip");
    CHECK(ok.frames[ok.tip_frame].name == "tip");
    CHECK(ok.spheres.size() >= 3);  // cylinder, box and sphere shapes became spheres
  }
  SECTION("floating and planar joints in the chain") {
    TempUrdf f(two_link_urdf("floating", ""));
    CHECK_THROWS_WITH(load_urdf<1>(f.path, "base", "tip"), Catch::Contains("'j2'") && Catch::Contains("floating"));
    TempUrdf g(two_link_urdf("planar", ""), "fabrics_test2.urdf");
    CHECK_THROWS_WITH(load_urdf<1>(g.path, "base", "tip"), Catch::Contains("'j2'") && Catch::Contains("planar"));
  }
  SECTION("revolute joint without limits") {
    TempUrdf f(two_link_urdf("revolute", ""));
    CHECK_THROWS_WITH(load_urdf<2>(f.path, "base", "tip"), Catch::Contains("'j2'") && Catch::Contains("limit"));
  }
  SECTION("non-positive-definite inertia") {
    TempUrdf f(two_link_urdf("revolute", "<limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/>",
                             "ixx=\"0.01\" iyy=\"-0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\""));
    CHECK_THROWS_WITH(load_urdf<2>(f.path, "base", "tip"), Catch::Contains("link 'b'") && Catch::Contains("positive definite"));
  }
  SECTION("bad sphere sidecar") {
    TempUrdf f(two_link_urdf());
    std::ofstream("/tmp/fabrics_spheres.yaml") << "collision_spheres:\n  b:\n  - center: [0, 0]\n    radius: 0.1\n";
    UrdfOptions o;
    o.spheres_file = "/tmp/fabrics_spheres.yaml";
    CHECK_THROWS_WITH(load_urdf<2>(f.path, "base", "tip", o), Catch::Contains("line 3") && Catch::Contains("3 numbers"));
    std::ofstream("/tmp/fabrics_spheres.yaml") << "collision_spheres:\n  nolink:\n  - center: [0, 0, 0]\n    radius: 0.1\n";
    CHECK_THROWS_WITH(load_urdf<2>(f.path, "base", "tip", o), Catch::Contains("unknown link 'nolink'"));
    std::remove("/tmp/fabrics_spheres.yaml");
  }
}

TEST_CASE("bundled models: kinematics against finite differences, including singular configurations", "[robot][kinematics]") {
  const RobotModel<7> panda = robots::panda();
  const RobotModel<6> ur5e = robots::ur5e();
  Rng rng(302);
  std::vector<Vec<7>> qs7 = {panda.q_neutral, Vec<7>::Zero(), Vec<7>(0, 0.3, 0, -0.0698, 0, 0, 0) /* elbow straight */};
  std::vector<Vec<6>> qs6 = {ur5e.q_neutral, Vec<6>::Zero() /* stretched: elbow singular */,
                             Vec<6>(0.2, -1.0, 1.2, -0.3, 0.0, 0.4) /* wrist 2 at 0: wrist axes aligned */};
  for (int k = 0; k < 3; ++k) {
    qs7.push_back(random_mat<7, 1>(rng, -1.5, 1.5));
    qs6.push_back(random_mat<6, 1>(rng, -3, 3));
  }
  // The same finite-difference battery as for random chains (test_robot_kinematics.cpp).
  for (const Vec<7>& q : qs7) {
    KinematicsData<7> d(panda), dp(panda), dm(panda);
    const Vec<7> qd = random_mat<7, 1>(rng);
    forward_kinematics(panda, d, q, qd);
    sphere_kinematics(panda, d);
    sphere_jdot_qdot(panda, d);
    forward_kinematics(panda, dp, Vec<7>(q + kFdStep * qd));
    forward_kinematics(panda, dm, Vec<7>(q - kFdStep * qd));
    sphere_kinematics(panda, dp);
    sphere_kinematics(panda, dm);
    for (int s = 0; s < static_cast<int>(panda.spheres.size()); ++s) {
      CHECK(rel_err(Eigen::Vector3d((dp.sphere_centers.row(s).transpose() - dm.sphere_centers.row(s).transpose()) / (2 * kFdStep)),
                    Eigen::Vector3d(d.sphere_jacobian(s) * qd)) < 1e-7);
      CHECK(rel_err(Eigen::Vector3d((dp.sphere_jacobian(s) - dm.sphere_jacobian(s)) * qd / (2 * kFdStep)),
                    Eigen::Vector3d(d.sphere_jdot_qdot.row(s).transpose())) < 1e-7);
    }
    check_ee_jacobian_fd<7>(panda, q);
  }
  for (const Vec<6>& q : qs6) check_ee_jacobian_fd<6>(ur5e, q);
  // the singular configurations really are singular (rank-deficient Jacobian)
  CHECK(Eigen::JacobiSVD<Mat<6, 6>>(ee_jacobian(ur5e, qs6[1])).singularValues()[5] < 1e-6);
  CHECK(Eigen::JacobiSVD<Mat<6, 6>>(ee_jacobian(ur5e, qs6[2])).singularValues()[5] < 1e-6);
}

TEST_CASE("bundled models: dynamics identities", "[robot][dynamics]") {
  Rng rng(303);
  const RobotModel<7> panda = robots::panda();
  const RobotModel<6> ur5e = robots::ur5e();
  DynamicsData<7> d7(panda);
  DynamicsData<6> d6(ur5e);
  for (int trial = 0; trial < 10; ++trial) {
    const Vec<7> q = random_mat<7, 1>(rng, -1.5, 1.5), qd = random_mat<7, 1>(rng, -2, 2), tau = random_mat<7, 1>(rng, -10, 10);
    CHECK(rel_err(rnea(panda, d7, q, qd, aba(panda, d7, q, qd, tau)), tau) < 1e-9);
    const Vec<6> q6 = random_mat<6, 1>(rng, -3, 3), qd6 = random_mat<6, 1>(rng, -2, 2), tau6 = random_mat<6, 1>(rng, -10, 10);
    CHECK(rel_err(rnea(ur5e, d6, q6, qd6, aba(ur5e, d6, q6, qd6, tau6)), tau6) < 1e-9);
  }
}
