// The dynamics hot path does not allocate (the method: malloc_counter.hpp).
#include <gtest/gtest.h>

#include "pysim/multibody/algorithms.hpp"
#include "pysim/multibody/description.hpp"
#include "pysim/multibody/integrator.hpp"

#include "malloc_counter.hpp"

namespace {

using namespace pysim::multibody;

const char* kTree = R"(body = base  inb = ground  joint = free
  prescribed = 1
  mass = 10
  inertia = 2 3 4
  bodytojoint = 0 0 0
  inbtojoint = 0 0 0
body = link  inb = base  joint = pin
  pin = 0 0 1
  mass = 1.5
  inertia = 0.02 0.03 0.025
  bodytojoint = 0.1 -0.05 0.02
  inbtojoint = 0.3 0.2 1.0
body = float  inb = link  joint = free
  mass = 0.8
  inertia = 0.004 0.005 0.006
  bodytojoint = -0.02 0.03 0.01
  inbtojoint = 0.05 0.1 -0.05
body = mirror  inb = float  joint = ujoint
  pin = 1 0 0
  pin = 0 0 1
  mass = 0.1
  inertia = 0.0001 0.0002 0.00015
  bodytojoint = 0 0 0
  inbtojoint = 0.0 0.05 0.0
  spring = 0.2 0.3
  damping = 0.01 0.01
bushing = mount  bodies = link float
  location = 0.05 0.12 -0.03
  stiffness = 10 20 30 0.5 0.6 0.7
  damping = 0.1 0.1 0.1 0.01 0.01 0.01
pointforce = coil  bodies = link float
  location = 0.1 0.1 0.0
  direction = 0 0 1
)";

}  // namespace

TEST(NoMalloc, CountingSeesAllocations) {
  // the instrument works: an Eigen dynamic vector allocates
  Counting c;
  Eigen::VectorXd x(100);
  x.setZero();
  EXPECT_GT(c.count(), 0);
}

TEST(NoMalloc, ForwardDynamicsDoesNotAllocate) {
  const Model m = parse_description(kTree, "<tree>");
  Data d(m);
  Eigen::VectorXd q = m.neutral(), v = Eigen::VectorXd::Constant(m.nv(), 0.1), tau = Eigen::VectorXd::Zero(m.nv());
  Eigen::VectorXd pf = Eigen::VectorXd::Constant(1, 0.5);
  BaseMotion base;
  base.omega_BB_BB = Vec3(0.1, 0.2, 0.3);
  const BodyForces fext(static_cast<size_t>(m.num_bodies()), Vec6::Constant(0.01));
  double sum = 0.0;
  {
    Counting c;
    for (int k = 0; k < 10; ++k) sum += forward_dynamics(m, d, base, q, v, tau, pf)[0];
    sum += aba(m, d, base, q, v, tau)[1];
    sum += aba(m, d, base, q, v, tau, fext)[1];
    sum += rnea(m, d, base, q, v, tau)[1];
    sum += rnea(m, d, base, q, v, tau, fext)[1];
    EXPECT_EQ(c.count(), 0);
  }
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(NoMalloc, IntegratorStepDoesNotAllocate) {
  const Model m = parse_description(kTree, "<tree>");
  std::string err;
  auto integ = Integrator::create(m, IntegratorOptions{}, err);
  ASSERT_TRUE(integ) << err;
  integ->set_state(0.0, m.neutral(), Eigen::VectorXd::Constant(m.nv(), 0.01), Vec4(0, 0, 0, 1));
  StepInputs u;
  u.tau = Eigen::VectorXd::Zero(m.nv());
  u.point_force = Eigen::VectorXd::Constant(1, 0.1);
  u.base.omega_BB_BB = Vec3(1e-3, 0, 0);
  ASSERT_TRUE(integ->advance(0.0, 1e-3, u, err)) << err;  // warm-up (first-call paths)
  bool ok = true;
  {
    Counting c;
    for (int k = 1; k < 50; ++k) ok = ok && integ->advance(k * 1e-3, 1e-3, u, err);
    EXPECT_EQ(c.count(), 0);
  }
  EXPECT_TRUE(ok) << err;
}
