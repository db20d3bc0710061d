// Subwindow layouts of modes 1, 2 and 3 (section 3.4), edge handling, options.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "pysim/processing/processor.hpp"

using namespace pysim::processing;

namespace {

bool inside(const Layout& l, int k) {
  return l.x0[k] >= 0 && l.x0[k] <= kMaxWindowOrigin && l.y0[k] >= 0 && l.y0[k] <= kMaxWindowOrigin;
}

int active(const Layout& l) {
  int n = 0;
  for (int k = 0; k < kWindows; ++k) n += l.x0[k] >= 0;
  return n;
}

}  // namespace

TEST(ProcessingLayout, Mode1SpreadsSixtyFourWindowsOverTheArray) {
  Layout l;
  ASSERT_EQ(make_layout(Config{}, 1, 0, 0, 0, 0, l), Status::Ok);
  std::set<std::pair<int, int>> cells;
  for (int k = 0; k < kWindows; ++k) {
    ASSERT_TRUE(inside(l, k));
    // Each window centred in its own 16 x 16 cell of an 8 x 8 grid.
    EXPECT_EQ((l.x0[k] + 2) % 16, 8);
    EXPECT_EQ((l.y0[k] + 2) % 16, 8);
    cells.insert({l.x0[k] / 16, l.y0[k] / 16});
  }
  EXPECT_EQ(cells.size(), 64u);
}

TEST(ProcessingLayout, Mode2IsAnOddArrayCentredOnTheRoundedReference) {
  for (int n : {1, 3, 5, 7}) {
    Config c;
    c.mode2_size = n;
    Layout l;
    ASSERT_EQ(make_layout(c, 2, 61.4, 70.6, 0, 0, l), Status::Ok);
    EXPECT_EQ(active(l), n * n);
    const int centre = (n * n) / 2;  // middle window of the array
    // Its centre is the rounded reference: the spot sits on the corner of its four central pixels.
    EXPECT_EQ(l.x0[centre] + 2, 61);
    EXPECT_EQ(l.y0[centre] + 2, 71);
    for (int r = 0; r < n; ++r)
      for (int q = 0; q < n; ++q) {
        const int k = r * n + q;
        ASSERT_TRUE(inside(l, k));
        EXPECT_EQ(l.x0[k], l.x0[0] + 4 * q);  // contiguous tiling
        EXPECT_EQ(l.y0[k], l.y0[0] + 4 * r);
      }
  }
}

TEST(ProcessingLayout, Mode2AtTheEdgeIsMovedInsideWhole) {
  Config c;  // 3 x 3: 12 px
  Layout l;
  for (auto [x, y] : {std::pair{0.2, 127.9}, std::pair{-40.0, 3.0}, std::pair{126.0, 126.0}, std::pair{1e9, -1e9}}) {
    ASSERT_EQ(make_layout(c, 2, x, y, 0, 0, l), Status::Ok);
    for (int k = 0; k < 9; ++k) ASSERT_TRUE(inside(l, k)) << x << "," << y << " k=" << k;
    for (int k = 0; k < 9; ++k) {
      EXPECT_EQ(l.x0[k], l.x0[0] + 4 * (k % 3));
      EXPECT_EQ(l.y0[k], l.y0[0] + 4 * (k / 3));
    }
    for (int k = 9; k < kWindows; ++k) EXPECT_LT(l.x0[k], 0);
  }
  ASSERT_EQ(make_layout(c, 2, 0.2, 127.9, 0, 0, l), Status::Ok);
  EXPECT_EQ(l.x0[0], 0);
  EXPECT_EQ(l.y0[0], 116);
}

TEST(ProcessingLayout, Mode3HasOneUplinkAndOneDownlinkWindow) {
  Config c;
  Layout l;
  ASSERT_EQ(make_layout(c, 3, 40.49, 30.51, 66.0, 90.2, l), Status::Ok);
  EXPECT_EQ(active(l), 2);
  EXPECT_EQ(l.x0[0] + 2, 40);
  EXPECT_EQ(l.y0[0] + 2, 31);
  EXPECT_EQ(l.x0[1] + 2, 66);
  EXPECT_EQ(l.y0[1] + 2, 90);
  EXPECT_EQ(window_role(3, 0, l.x0[0]), WindowRole::Uplink);
  EXPECT_EQ(window_role(3, 1, l.x0[1]), WindowRole::Downlink);
  // At the edge each window is moved inside.
  ASSERT_EQ(make_layout(c, 3, 0.4, 127.6, 200.0, -3.0, l), Status::Ok);
  EXPECT_EQ(l.x0[0], 0);
  EXPECT_EQ(l.y0[0], 124);
  EXPECT_EQ(l.x0[1], 124);
  EXPECT_EQ(l.y0[1], 0);
}

TEST(ProcessingLayout, Mode3BackgroundWindowsKeepAwayFromTheSpots) {
  Config c;
  c.mode3_background_windows = 20;
  Layout l;
  ASSERT_EQ(make_layout(c, 3, 64.0, 64.0, 90.0, 90.0, l), Status::Ok);
  EXPECT_EQ(active(l), 22);
  std::set<std::pair<int, int>> seen;
  for (int k = 2; k < 22; ++k) {
    ASSERT_TRUE(inside(l, k));
    const double cx = l.x0[k] + 2, cy = l.y0[k] + 2;
    EXPECT_FALSE(std::fabs(cx - 64) < 16 && std::fabs(cy - 64) < 16);
    EXPECT_FALSE(std::fabs(cx - 90) < 16 && std::fabs(cy - 90) < 16);
    EXPECT_TRUE(seen.insert({l.x0[k], l.y0[k]}).second);
    EXPECT_EQ(window_role(3, k, l.x0[k]), WindowRole::Background);
  }
}

TEST(ProcessingLayout, BadInputsGiveAStatusAndTheMode1Layout) {
  Layout l;
  EXPECT_EQ(make_layout(Config{}, 4, 0, 0, 0, 0, l), Status::BadMode);
  EXPECT_EQ(active(l), 64);
  EXPECT_EQ(make_layout(Config{}, 2, NAN, 3, 0, 0, l), Status::BadInput);
  EXPECT_EQ(make_layout(Config{}, 3, 3, 3, INFINITY, 0, l), Status::BadInput);
  EXPECT_EQ(l.x0[5], 16 * 5 + 6);
  EXPECT_STRNE(status_message(Status::BadLayout), "");
}
