// The plant's step does not allocate (the method: malloc_counter.hpp).
#include <gtest/gtest.h>

#include "pysim/transceiver/plant.hpp"

#include "malloc_counter.hpp"

TEST(NoMalloc, PlantStepDoesNotAllocate) {
  using namespace pysim::transceiver;
  std::string err;
  auto plant = Plant::create(PlantParams{}, err);
  ASSERT_TRUE(plant) << err;
  PlantInputs u;
  PlantOutputs y;
  ASSERT_TRUE(plant->initialize(0.0, u, y, err)) << err;
  u.w_BB_BB = Eigen::Vector3d(1e-4, -2e-5, 3e-5);
  u.dw_BB_BB = Eigen::Vector3d(1e-5, 0.0, -1e-5);
  u.voicecoil_f << 1e-4, -1e-4, 2e-4, 0.0, 1e-4, -3e-4;
  u.fsm_tau << 1e-8, -1e-8;
  u.gimbal_tau << 1e-5, 0.0;
  ASSERT_TRUE(plant->step(0.0, 1e-3, u, y, err)) << err;
  bool ok = true;
  {
    Counting c;
    for (int k = 1; k < 100; ++k) ok = ok && plant->step(k * 1e-3, 1e-3, u, y, err);
    EXPECT_EQ(c.count(), 0);
  }
  EXPECT_TRUE(ok) << err;
  {
    std::vector<uint8_t> buf;
    buf.reserve(4096);
    Counting c;
    plant->save_state(buf);
    EXPECT_EQ(c.count(), 0);  // into reserved space: usable from an FMU's getFMUstate without allocating
    ASSERT_TRUE(plant->restore_state(buf.data(), buf.size(), err)) << err;
  }
}
