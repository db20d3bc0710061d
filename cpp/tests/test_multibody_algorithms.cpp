// The multibody core: description loader, CRBA against RNEA, ABA against the mass matrix, energy, integrator.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include <Eigen/Eigenvalues>

#include "pysim/multibody/algorithms.hpp"
#include "pysim/multibody/description.hpp"
#include "pysim/multibody/integrator.hpp"

using namespace pysim::multibody;

namespace {

// A small tree with every joint type and offsets everywhere.
const char* kTree = R"(# test tree
body = base  inb = ground  joint = free
  prescribed = 1
  mass = 10
  inertia = 2 3 4
  bodytojoint = 0 0 0
  inbtojoint = 0 0 0
body = link  inb = base  joint = pin
  pin = 0 1 1
  mass = 1.5
  inertia = 0.02 0.001 0   0.001 0.03 0   0 0 0.025
  bodytojoint = 0.1 -0.05 0.02
  inbtojoint = 0.3 0.2 1.0
  spring = 3.0
body = float  inb = link  joint = free
  mass = 0.8
  inertia = 0.004 0.005 0.006
  bodytojoint = -0.02 0.03 0.01
  inbtojoint = 0.05 0.1 -0.05
body = mirror  inb = float  joint = ujoint
  pin = 1 0 0
  pin = 0.3 0 1
  mass = 0.1
  inertia = 0.0001 0.0002 0.00015
  bodytojoint = 0.01 0.0 -0.02
  inbtojoint = 0.0 0.05 0.0
  spring = 0.2 0.3
bushing = mount  bodies = link float
  location = 0.05 0.12 -0.03
  stiffness = 10 20 30 0.5 0.6 0.7
pointforce = coil  bodies = link float
  location = 0.1 0.1 0.0
  direction = 0 0 1
)";

Model tree() { return parse_description(kTree, "<test tree>"); }

Eigen::VectorXd random_q(const Model& m, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 0.5);
  Eigen::VectorXd q = m.neutral();
  for (const Body& b : m.bodies()) {
    if (b.joint == JointType::Pin || b.joint == JointType::UJoint) {
      for (int k = 0; k < b.nq; ++k) q[b.q_index + k] = n(rng);
    } else if (b.joint == JointType::Free) {
      for (int k = 0; k < 3; ++k) q[b.q_index + k] = 0.01 * n(rng);
      Vec4 qq(n(rng), n(rng), n(rng), 1.0 + n(rng));
      q.segment<4>(b.q_index + 3) = qq.normalized();
    }
  }
  return q;
}

Eigen::VectorXd random_v(const Model& m, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::VectorXd v(m.nv());
  for (int i = 0; i < m.nv(); ++i) v[i] = n(rng);
  return v;
}

std::string error_of(const std::string& text) {
  try {
    parse_description(text, "<bad>");
  } catch (const DescriptionError& e) {
    return e.what();
  }
  return "";
}

std::string replaced(const std::string& s, const std::string& a, const std::string& b) {
  std::string out = s;
  const auto p = out.find(a);
  EXPECT_NE(p, std::string::npos) << a;
  out.replace(p, a.size(), b);
  return out;
}

}  // namespace

TEST(Description, ReadsTheTree) {
  const Model m = tree();
  ASSERT_EQ(m.num_bodies(), 4);
  EXPECT_EQ(m.nq(), 1 + 7 + 2);
  EXPECT_EQ(m.nv(), 1 + 6 + 2);
  EXPECT_EQ(m.body(2).joint, JointType::Free);
  EXPECT_EQ(m.body(3).parent, 2);
  EXPECT_NEAR((m.body(1).axis[0] - Vec3(0, 1, 1).normalized()).norm(), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.body(3).spring[1], 0.3);
  // reference mass-centre positions add up: base 0 -> link (0.3,0.2,1.0) - (0.1,-0.05,0.02)
  EXPECT_NEAR((m.body(1).r_ref - Vec3(0.2, 0.25, 0.98)).norm(), 0.0, 1e-15);
  ASSERT_EQ(m.bushings().size(), 1u);
  EXPECT_NEAR((m.bushings()[0].location_b - (m.body(1).r_ref + Vec3(0.05, 0.12, -0.03) - m.body(2).r_ref)).norm(),
              0.0, 1e-15);
}

TEST(Description, ErrorsNameTheLineKeyAndValue) {
  const std::string t = kTree;
  EXPECT_EQ(error_of(replaced(t, "mass = 1.5", "mass = -1.5")),
            "<bad>:10: body 'link' key 'mass' value '-1.5': expected a positive mass");
  EXPECT_NE(error_of(replaced(t, "inertia = 2 3 4", "inertia = 2 3 -4")).find("<bad>:5: body 'base' key 'inertia'"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(t, "inertia = 2 3 4", "inertia = 2 3 4 5")).find("expected 3 or 9 numbers but found 4"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(t, "  spring = 3.0\n", "  sprung = 3.0\n")).find("<bad>:14: unknown key 'sprung'"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(t, "inb = link  joint = free", "inb = mirror  joint = free"))
                .find("<bad>:15: body 'float' key 'inb' value 'mirror': no such body before this one"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(t, "pin = 0.3 0 1", "pin = 1 0 0")).find("the two u-joint pins are parallel"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(t, "stiffness = 10 20 30 0.5 0.6 0.7", "stiffness = 10 20 -30 0.5 0.6 0.7"))
                .find("positive semi-definite"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(t, "  mass = 0.8\n", "")).find("<bad>:15: body 'float': missing key 'mass'"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(t, "prescribed = 1", "prescribed = 0")).find("the base must be a free (sixdof) joint"),
            std::string::npos);
  EXPECT_NE(error_of("mass = 3\n").find("<bad>:1: key 'mass' outside a block"), std::string::npos);
  EXPECT_NE(error_of(replaced(t, "bodytojoint = 0.1 -0.05 0.02", "bodytojoint = 0.1 -0.05 nan"))
                .find("value 'nan': expected a finite number"),
            std::string::npos);
  try {
    load_description("/nonexistent/file.sys");
    FAIL();
  } catch (const DescriptionError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/file.sys:0: cannot open the description file");
  }
}

TEST(Algorithms, CrbaColumnsAreRneaDifferencesAndAbaInvertsIt) {
  const Model m = tree();
  Data d(m);
  std::mt19937_64 rng(1);
  BaseMotion base;
  base.q_IF2BB = Vec4(0.1, 0.2, -0.1, 0.95).normalized();
  base.omega_BB_BB = Vec3(0.1, -0.2, 0.05);
  base.domega_BB_BB = Vec3(0.3, 0.1, -0.2);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = random_q(m, rng), v = random_v(m, rng), tau = random_v(m, rng);
    const Eigen::MatrixXd M = crba(m, d, q);
    EXPECT_NEAR((M - M.transpose()).norm(), 0.0, 1e-14 * M.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M).eigenvalues().minCoeff(), 0.0);
    const Eigen::VectorXd bias = rnea(m, d, base, q, v, Eigen::VectorXd::Zero(m.nv()));
    for (int j = 0; j < m.nv(); ++j) {
      const Eigen::VectorXd col = rnea(m, d, base, q, v, Eigen::VectorXd::Unit(m.nv(), j)) - bias;
      EXPECT_NEAR((col - M.col(j)).norm(), 0.0, 1e-12 * M.norm());
    }
    const Eigen::VectorXd a = aba(m, d, base, q, v, tau);
    EXPECT_NEAR((M * a + bias - tau).norm(), 0.0, 1e-11 * (tau.norm() + bias.norm()));
  }
}

TEST(Algorithms, ForwardDynamicsAddsTheForceElements) {
  const Model m = tree();
  Data d(m);
  std::mt19937_64 rng(2);
  const Eigen::VectorXd q = random_q(m, rng), v = random_v(m, rng);
  Eigen::VectorXd pf(1);
  pf << 0.7;
  BaseMotion base;
  const Eigen::VectorXd a = forward_dynamics(m, d, base, q, v, Eigen::VectorXd::Zero(m.nv()), pf);
  // Same accelerations from RNEA with the force elements as external forces.
  forward_kinematics(m, d, base, q, v);
  compute_forces(m, d, q, v, pf);
  const Eigen::VectorXd passive = d.tau_passive;
  const BodyForces fext = d.f_ext;
  const Eigen::VectorXd tau = rnea(m, d, base, q, v, a, fext);
  EXPECT_NEAR((tau - passive).norm(), 0.0, 1e-11 * std::max(1.0, passive.norm()));
  // And from ABA with the same external forces and the joint springs and dampers as joint forces: bit for
  // bit, since forward_dynamics is exactly that.
  const Eigen::VectorXd a_aba = aba(m, d, base, q, v, passive, fext);
  EXPECT_EQ(a_aba, a);
}

TEST(Algorithms, ExternalForcesAreArgumentsNotLeftovers) {
  // The result of aba and rnea depends on their arguments only, not on what an earlier call left in Data.
  const Model m = tree();
  Data d(m), fresh(m);
  std::mt19937_64 rng(4);
  const Eigen::VectorXd q = random_q(m, rng), v = random_v(m, rng), tau = random_v(m, rng);
  Eigen::VectorXd pf(1);
  pf << 0.7;
  BaseMotion base;
  base.omega_BB_BB = Vec3(0.1, -0.2, 0.05);
  forward_dynamics(m, d, base, q, v, tau, pf);  // leaves the force elements in d.f_ext
  const Eigen::VectorXd a = aba(m, d, base, q, v, tau);
  EXPECT_EQ(a, aba(m, fresh, base, q, v, tau));
  EXPECT_EQ(rnea(m, d, base, q, v, a), rnea(m, fresh, base, q, v, a));
  // A zero force per body is the same as none.
  const BodyForces zero(static_cast<size_t>(m.num_bodies()), Vec6::Zero());
  EXPECT_EQ(aba(m, d, base, q, v, tau, zero), a);
  EXPECT_EQ(rnea(m, d, base, q, v, a, zero), rnea(m, fresh, base, q, v, a));
  // A force on one body changes the accelerations by M^-1 J^T f: checked against RNEA, which inverts ABA.
  BodyForces f = zero;
  f[static_cast<size_t>(m.num_bodies() - 1)] << 0.01, -0.02, 0.03, 0.5, -0.4, 0.3;
  const Eigen::VectorXd af = aba(m, d, base, q, v, tau, f);
  EXPECT_GT((af - a).norm(), 1e-6);
  EXPECT_NEAR((rnea(m, d, base, q, v, af, f) - tau).norm(), 0.0, 1e-11 * std::max(1.0, tau.norm()));
}

TEST(Integrator, ConservesEnergyAndRejectsBadOptions) {
  const Model m = tree();  // springs and a bushing, no dampers
  std::string err;
  IntegratorOptions bad;
  bad.rtol = -1;
  EXPECT_EQ(Integrator::create(m, bad, err), nullptr);
  EXPECT_NE(err.find("rtol"), std::string::npos);
  IntegratorOptions o;
  o.rtol = 1e-11;
  o.atol = 1e-14;
  auto integ = Integrator::create(m, o, err);
  ASSERT_TRUE(integ) << err;
  std::mt19937_64 rng(3);
  Eigen::VectorXd q = random_q(m, rng);
  const Eigen::VectorXd v = 0.1 * random_v(m, rng);
  integ->set_state(0.0, q, v, Vec4(0, 0, 0, 1));
  Data d(m);
  const double E0 = mechanical_energy(m, d, BaseMotion{}, integ->q(), integ->v());
  StepInputs u;
  u.tau = Eigen::VectorXd::Zero(m.nv());
  u.point_force = Eigen::VectorXd::Zero(1);
  for (int k = 0; k < 200; ++k) ASSERT_TRUE(integ->advance(k * 0.01, 0.01, u, err)) << err;
  const double E1 = mechanical_energy(m, d, BaseMotion{}, integ->q(), integ->v());
  EXPECT_LT(std::abs(E1 - E0) / E0, 1e-7);
  // quaternions stay unit at communication points
  EXPECT_NEAR(integ->q().segment<4>(m.body(2).q_index + 3).norm(), 1.0, 1e-15);
}

TEST(Integrator, ReportsCvodeFailureAsAnError) {
  const Model m = tree();
  std::string err;
  IntegratorOptions o;
  o.max_steps = 2;  // far too few for a stiff spring over a long step
  auto integ = Integrator::create(m, o, err);
  ASSERT_TRUE(integ) << err;
  std::mt19937_64 rng(4);
  const Eigen::VectorXd q0 = random_q(m, rng);
  integ->set_state(0.0, q0, random_v(m, rng), Vec4(0, 0, 0, 1));
  StepInputs u;
  u.tau = Eigen::VectorXd::Zero(m.nv());
  u.point_force = Eigen::VectorXd::Zero(1);
  EXPECT_FALSE(integ->advance(0.0, 10.0, u, err));
  EXPECT_NE(err.find("CVODE failed"), std::string::npos) << err;
  EXPECT_NE(err.find("CV_TOO_MUCH_WORK"), std::string::npos) << err;
  EXPECT_TRUE(integ->q() == q0);  // the state stays that of t
}
