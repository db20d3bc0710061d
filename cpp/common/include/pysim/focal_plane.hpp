// The focal-plane numbers every part of pysim shares: the detector array that counts photons, the processing
// that reads its windows, and the optics that put the spots on it. One definition here (header only, target
// pysim_common); Python sees the same numbers as pysim._core.constants, and pysim/constants.py re-exports them.
//
// Pixel convention (docs/detector.md): x is the column and y the row; pixel (row i, column j) covers
// [j, j+1) x [i, i+1) (pixel centres at +0.5), so a spot at (x, y) = (64, 64) sits on the corner of the four
// central pixels; the pixel index is kSide i + j. A readout window k with top-left pixel (x0, y0) is read in the
// order 16 k + 4 i + j for its row i and column j (docs/fmus.md, PhotonCountingDetector U, V, S).
#pragma once

namespace pysim::focal_plane {

inline constexpr int kSide = 128;                              //!< [px] pixels per side of the array
inline constexpr int kPixels = kSide * kSide;                  //!< 16384 pixels
inline constexpr int kWindowSide = 4;                          //!< [px] side of a readable subwindow
inline constexpr int kWindowPixels = kWindowSide * kWindowSide;  //!< 16 pixels per subwindow
inline constexpr int kWindows = 64;                            //!< readable subwindows per frame
inline constexpr int kReadPixels = kWindows * kWindowPixels;   //!< 1024 counters of each kind per frame
inline constexpr int kMaxWindowOrigin = kSide - kWindowSide;   //!< [px] 124: last top-left pixel of a window

inline constexpr double kPixelsPerRadian = 125000.0;  //!< [px/rad] K_OS = 1/8e-6, optical sensitivity (eq. 8)
inline constexpr double kBoresightX = 64.0;           //!< [px] uplink spot, column, every attitude at identity (eq. 7)
inline constexpr double kBoresightY = 64.0;           //!< [px] ... row
inline constexpr double kFoldOffsetX = 26.0;          //!< [px] downlink minus uplink spot at identity, column (eq. 18)
inline constexpr double kFoldOffsetY = 26.0;          //!< [px] ... row (the fold mirror)

static_assert(kWindowPixels == 16 && kReadPixels == 1024, "the readout order 16 k + 4 i + j assumes 4 x 4 windows");
static_assert(kBoresightX + kFoldOffsetX + kWindowSide <= kSide && kBoresightY + kFoldOffsetY + kWindowSide <= kSide,
              "the downlink spot at identity must fit a window on the array");

}  // namespace pysim::focal_plane
