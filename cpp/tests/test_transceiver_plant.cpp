// The transceiver plant library: reference outputs, K_vcf/K_pose, optics, noise, saved state, errors and the
// allocation-free step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "pysim/focal_plane.hpp"
#include "pysim/multibody/description.hpp"
#include "pysim/transceiver/plant.hpp"

using namespace pysim::transceiver;

namespace {

std::unique_ptr<Plant> make(PlantParams p = {}) {
  std::string err;
  auto plant = Plant::create(p, err);
  EXPECT_TRUE(plant) << err;
  return plant;
}

PlantInputs moving_inputs(int k) {
  PlantInputs u;
  const double t = k * 1e-3;
  u.w_BB_BB = Eigen::Vector3d(1e-4, 0.0, 2e-5 * std::sin(4 * t));
  u.dw_BB_BB = Eigen::Vector3d(0.0, 0.0, 8e-5 * std::cos(4 * t));
  for (int i = 0; i < 6; ++i) u.voicecoil_f[i] = 1e-4 * std::sin((i + 1) * t);
  u.fsm_tau = Eigen::Vector2d(1e-8, -2e-8);
  return u;
}

}  // namespace

TEST(Transceiver, BuiltInOpticsAreTheFocalPlaneInterfaceNumbers) {
  // The built-in transceiver.sys sets the optics from its own block; they must be the numbers the detector and
  // the processing are built for (pysim/focal_plane.hpp), and a plant at rest puts the spots where they say.
  namespace fp = pysim::focal_plane;
  auto plant = make();
  ASSERT_TRUE(plant);
  const Optics& o = plant->transceiver().optics;
  EXPECT_EQ(o.pixels_per_radian, fp::kPixelsPerRadian);
  EXPECT_EQ(o.centre, Eigen::Vector2d(fp::kBoresightX, fp::kBoresightY));
  EXPECT_EQ(o.fold_offset, Eigen::Vector2d(fp::kFoldOffsetX, fp::kFoldOffsetY));
  PlantOutputs y;
  std::string err;
  ASSERT_TRUE(plant->initialize(0.0, PlantInputs{}, y, err)) << err;
  EXPECT_EQ(y.uplink_x, fp::kBoresightX);
  EXPECT_EQ(y.uplink_y, fp::kBoresightY);
  EXPECT_EQ(y.downlink_x, fp::kBoresightX + fp::kFoldOffsetX);
  EXPECT_EQ(y.downlink_y, fp::kBoresightY + fp::kFoldOffsetY);
}

TEST(Transceiver, BuiltInDescriptionAndReferenceOutputs) {
  auto plant = make();
  ASSERT_TRUE(plant);
  PlantOutputs y;
  std::string err;
  ASSERT_TRUE(plant->initialize(0.0, PlantInputs{}, y, err)) << err;
  EXPECT_EQ(y.uplink_x, 64.0);
  EXPECT_EQ(y.uplink_y, 64.0);
  EXPECT_EQ(y.downlink_x, 90.0);
  EXPECT_EQ(y.downlink_y, 90.0);
  EXPECT_TRUE(y.lvdt_s.isZero(0.0));
  EXPECT_EQ(plant->model().num_bodies(), 5);
  EXPECT_NE(builtin_description().find("body = platform  inb = outer_gimbal  joint = free"), std::string::npos);
}

TEST(Transceiver, KvcfAndKposeInvertTheirMaps) {
  auto plant = make();
  const IsolatorGeometry& g = plant->transceiver().geometry;
  EXPECT_NEAR((plant->K_vcf() * k_vcf_inverse(g) - Mat6::Identity()).norm(), 0.0, 1e-12);
  Vec6 pose;
  pose << 1e-7, -2e-7, 3e-7, 2e-7, 1e-7, -1e-7;
  const Vec6 s = lvdt_displacements(g, pose.head<3>(), pose_quaternion(pose));
  EXPECT_NEAR((plant->K_pose() * s - pose).norm(), 0.0, 1e-5 * pose.norm());
}

TEST(Transceiver, FsmPinOneDoublesTheAngle) {
  auto plant = make();
  const Optics& o = plant->transceiver().optics;
  const double a = 1e-6;
  const Downlink d = downlink(o, a, 0.0, Vec4(0, 0, 0, 1));
  EXPECT_NEAR(d.position[0] - 90.0, 2.0 * o.pixels_per_radian * a, 1e-9);
  EXPECT_NEAR(d.az, -2.0 * a, 1e-15);
  EXPECT_NEAR(std::acos(-o.fsm_normal_PF.dot(o.downlink_incident_PF)), 22.5 * M_PI / 180.0, 1e-14);
}

TEST(Transceiver, SameSeedSameNoiseAndSavedStateReplays) {
  PlantParams p;
  p.seed = 1234;
  auto a = make(p), b = make(p);
  PlantOutputs ya, yb;
  std::string err;
  ASSERT_TRUE(a->initialize(0.0, PlantInputs{}, ya, err));
  ASSERT_TRUE(b->initialize(0.0, PlantInputs{}, yb, err));
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(a->step(k * 1e-3, 1e-3, moving_inputs(k), ya, err)) << err;
    ASSERT_TRUE(b->step(k * 1e-3, 1e-3, moving_inputs(k), yb, err)) << err;
    ASSERT_EQ(ya.lvdt_s, yb.lvdt_s);
  }
  std::vector<uint8_t> saved;
  a->save_state(saved);
  std::vector<PlantOutputs> first;
  for (int k = 100; k < 150; ++k) {
    ASSERT_TRUE(a->step(k * 1e-3, 1e-3, moving_inputs(k), ya, err));
    first.push_back(ya);
  }
  ASSERT_TRUE(b->restore_state(saved.data(), saved.size(), err)) << err;
  for (int k = 100; k < 150; ++k) {
    ASSERT_TRUE(b->step(k * 1e-3, 1e-3, moving_inputs(k), yb, err));
    const PlantOutputs& r = first[static_cast<size_t>(k - 100)];
    ASSERT_EQ(yb.lvdt_s, r.lvdt_s);
    ASSERT_EQ(yb.q_IF2PF, r.q_IF2PF);
    ASSERT_EQ(yb.uplink_x, r.uplink_x);
    ASSERT_EQ(yb.downlink_el, r.downlink_el);
  }
  EXPECT_FALSE(b->restore_state(saved.data(), saved.size() - 3, err));
  EXPECT_NE(err.find("bytes do not hold"), std::string::npos);
}

TEST(Transceiver, BadInputsAndDescriptionsAreErrorsNotCrashes) {
  auto plant = make();
  PlantOutputs y;
  std::string err;
  ASSERT_TRUE(plant->initialize(0.0, PlantInputs{}, y, err));
  PlantInputs u;
  u.fsm_tau[1] = std::nan("");
  EXPECT_FALSE(plant->step(0.0, 1e-3, u, y, err));
  EXPECT_EQ(err, "input fsm.tau[2] = nan: expected a finite number");
  u = PlantInputs{};
  u.q_IF2BB = Eigen::Vector4d(0, 0, 0.1, 1.0);
  EXPECT_FALSE(plant->step(0.0, 1e-3, u, y, err));
  EXPECT_NE(err.find("expected a unit quaternion"), std::string::npos);

  std::string text = builtin_description();
  const std::string from = "  mass = 4.0 ", to = "  mass = -4.0 ";
  const auto pos = text.find(from);
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, from.size(), to);
  const std::string path = ::testing::TempDir() + "pysim_bad_transceiver.sys";
  std::ofstream(path) << text;
  PlantParams p;
  p.description_file = path;
  EXPECT_EQ(Plant::create(p, err), nullptr);
  EXPECT_NE(err.find(path + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("body 'outer_gimbal' key 'mass' value '-4.0': expected a positive mass"), std::string::npos) << err;
  std::remove(path.c_str());
}
