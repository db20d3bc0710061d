#include "pysim/detector/array.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "pysim/detector/random.hpp"

namespace pysim::detector {

namespace {

std::string fmt(const char* name, double value, const char* expected) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s = %.17g, expected %s", name, value, expected);
  return buf;
}

bool finite(double x) { return std::isfinite(x); }

// Fraction of a unit Gaussian (centre c, width s) on [a, b); erfc on the side away from the centre keeps
// the far tail accurate.
double gauss_fraction(double a, double b, double c, double s) {
  const double k = 1.0 / (std::sqrt(2.0) * s);
  const double za = (a - c) * k, zb = (b - c) * k;
  if (za > 0.0) return 0.5 * (std::erfc(za) - std::erfc(zb));
  if (zb < 0.0) return 0.5 * (std::erfc(-zb) - std::erfc(-za));
  return 1.0 - 0.5 * (std::erfc(-za) + std::erfc(zb));
}

// Integral of sqrt(R^2 - t^2) from 0 to x, |x| <= R.
double half_chord_integral(double x, double R) {
  x = std::clamp(x, -R, R);
  return 0.5 * (x * std::sqrt(std::max(R * R - x * x, 0.0)) + R * R * std::asin(x / R));
}

// Exact area of the disc of radius R at the origin inside the rectangle [x0, x1] x [y0, y1].
double disc_rect_area(double R, double x0, double x1, double y0, double y1) {
  const double a = std::max(x0, -R), b = std::min(x1, R);
  if (!(a < b) || y0 >= R || y1 <= -R) return 0.0;
  // Break [a, b] where the circle crosses y = y0 or y = y1: in between, the clipped chord is one formula.
  double pts[6];
  int n = 0;
  pts[n++] = a;
  for (double y : {y0, y1}) {
    if (std::fabs(y) < R) {
      const double c = std::sqrt(R * R - y * y);
      if (-c > a && -c < b) pts[n++] = -c;
      if (c > a && c < b) pts[n++] = c;
    }
  }
  pts[n++] = b;
  for (int i = 1; i < n; ++i)  // insertion sort of at most 6 values (std::sort trips GCC 12's -Warray-bounds)
    for (int j = i; j > 0 && pts[j - 1] > pts[j]; --j) std::swap(pts[j - 1], pts[j]);
  double area = 0.0;
  for (int i = 0; i + 1 < n; ++i) {
    const double u = pts[i], w = pts[i + 1];
    if (!(w > u)) continue;
    const double m = 0.5 * (u + w), s = std::sqrt(R * R - m * m);
    if (std::min(y1, s) <= std::max(y0, -s)) continue;
    const double circle = half_chord_integral(w, R) - half_chord_integral(u, R);
    const double top = y1 < s ? y1 * (w - u) : circle;
    const double bottom = y0 > -s ? y0 * (w - u) : -circle;
    area += top - bottom;
  }
  return area;
}

}  // namespace

std::string check(const ArrayParams& p) {
  if (!finite(p.slot_time) || !(p.slot_time > 0.0)) return fmt("slot_time", p.slot_time, "a finite number > 0 [s]");
  if (!finite(p.counter_offset) || p.counter_offset < 0.0 || p.counter_offset >= 1.0)
    return fmt("counter_offset", p.counter_offset, "0 <= E < 1 (fraction of a slot)");
  if (!finite(p.background_flux) || p.background_flux < 0.0)
    return fmt("background.flux", p.background_flux, "a finite number >= 0 [photons/s/pixel]");
  if (!finite(p.uplink_sigma) || !(p.uplink_sigma > 0.0))
    return fmt("uplink.sigma", p.uplink_sigma, "a finite number > 0 [px]");
  if (!finite(p.downlink_sigma) || !(p.downlink_sigma > 0.0))
    return fmt("downlink.sigma", p.downlink_sigma, "a finite number > 0 [px]");
  if (!finite(p.earth_diameter) || p.earth_diameter < 0.0)
    return fmt("earth.diameter", p.earth_diameter, "a finite number >= 0 [px]");
  if (!finite(p.earth_flux) || p.earth_flux < 0.0)
    return fmt("earth.flux", p.earth_flux, "a finite number >= 0 [photons/s/pixel]");
  if (!finite(p.earth_phase) || p.earth_phase < 0.0 || p.earth_phase > 1.0)
    return fmt("earth.phase", p.earth_phase, "0 <= phase <= 1 (lit fraction of the disc)");
  if (!finite(p.earth_offset_x)) return fmt("earth.offset[1]", p.earth_offset_x, "a finite number [px]");
  if (!finite(p.earth_offset_y)) return fmt("earth.offset[2]", p.earth_offset_y, "a finite number [px]");
  if (!finite(p.earth_bright_limb_angle))
    return fmt("earth.bright_limb_angle", p.earth_bright_limb_angle, "a finite number [rad]");
  return "";
}

std::string check(const SpotInputs& in) {
  if (!finite(in.uplink_x)) return fmt("uplink.x", in.uplink_x, "a finite number [px]");
  if (!finite(in.uplink_y)) return fmt("uplink.y", in.uplink_y, "a finite number [px]");
  if (!finite(in.uplink_flux) || in.uplink_flux < 0.0)
    return fmt("uplink.flux", in.uplink_flux, "a finite number >= 0 [photons/s]");
  if (!finite(in.downlink_x)) return fmt("downlink.x", in.downlink_x, "a finite number [px]");
  if (!finite(in.downlink_y)) return fmt("downlink.y", in.downlink_y, "a finite number [px]");
  if (!finite(in.downlink_flux) || in.downlink_flux < 0.0)
    return fmt("downlink.flux", in.downlink_flux, "a finite number >= 0 [photons/s]");
  return "";
}

std::string check_windows(const int32_t* x0, const int32_t* y0, int n) {
  constexpr int kMax = kSide - kWindowSide;
  for (int k = 0; k < n; ++k) {
    if (x0[k] < 0) continue;  // switched off (docs/detector.md)
    if (x0[k] > kMax || y0[k] < 0 || y0[k] > kMax) {
      char buf[200];
      std::snprintf(buf, sizeof(buf),
                    "window %d: top-left pixel (x0 = %d, y0 = %d) puts the 4x4 window partly outside the "
                    "128x128 array, expected 0 <= x0, y0 <= %d (or x0 < 0 to switch it off)",
                    k + 1, x0[k], y0[k], kMax);
      return buf;
    }
  }
  return "";
}

std::vector<double> read_background_map(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("background.file '" + path + "': cannot open the file");
  std::vector<double> map;
  map.reserve(kPixels);
  std::string line;
  int line_no = 0, rows = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const auto where = "background.file '" + path + "', line " + std::to_string(line_no) + ": ";
    if (rows == kSide) throw std::runtime_error(where + "more than 128 rows of values, expected 128");
    const char* s = line.c_str();
    int count = 0;
    for (;;) {
      while (*s == ' ' || *s == '\t' || *s == ',' || *s == '\r') ++s;
      if (*s == '\0') break;
      char* end = nullptr;
      const double v = std::strtod(s, &end);
      if (end == s) throw std::runtime_error(where + "'" + std::string(s).substr(0, 20) + "' is not a number");
      if (!std::isfinite(v) || v < 0.0)
        throw std::runtime_error(where + "value " + std::to_string(count + 1) + " = " + std::to_string(v) +
                                 ", expected a finite number >= 0 [photons/s/pixel]");
      map.push_back(v);
      ++count;
      s = end;
    }
    if (count != kSide)
      throw std::runtime_error(where + std::to_string(count) + " values, expected 128 (one row of the array)");
    ++rows;
  }
  if (rows != kSide)
    throw std::runtime_error("background.file '" + path + "': " + std::to_string(rows) +
                             " rows of values, expected 128");
  return map;
}

ArrayModel::ArrayModel(const ArrayParams& p, std::vector<double> background_map) : p_(p), map_(std::move(background_map)) {
  const std::string err = check(p_);
  if (!err.empty()) throw std::invalid_argument(err);
  if (!map_.empty()) {
    if (map_.size() != static_cast<size_t>(kPixels))
      throw std::invalid_argument("background map: " + std::to_string(map_.size()) +
                                  " values, expected 16384 (128 x 128, row-major)");
    for (size_t i = 0; i < map_.size(); ++i)
      if (!std::isfinite(map_[i]) || map_[i] < 0.0)
        throw std::invalid_argument("background map: pixel " + std::to_string(i) + " = " + std::to_string(map_[i]) +
                                    ", expected a finite number >= 0 [photons/s/pixel]");
  }
}

double ArrayModel::earth_coverage(int row, int col, double xc, double yc) const {
  const double R = 0.5 * p_.earth_diameter, k = p_.earth_phase;
  if (!(R > 0.0) || !(k > 0.0)) return 0.0;
  const double x0 = col - xc, x1 = x0 + 1.0, y0 = row - yc, y1 = y0 + 1.0;  // pixel relative to the centre
  const double dx = std::max({x0, -x1, 0.0}), dy = std::max({y0, -y1, 0.0});
  if (dx * dx + dy * dy >= R * R) return 0.0;
  if (k >= 1.0) return disc_rect_area(R, x0, x1, y0, y1);  // full disc: exact
  // Lit part of the disc (section 2.5.1's full / half / crescent Earth): in coordinates u along the lit-limb
  // direction and v across it, the chord at v spans |u| <= h(v) = sqrt(R^2 - v^2) and the terminator (an
  // ellipse) is at u = (1 - 2k) h(v), so the lit area is k pi R^2.
  const double c = std::cos(p_.earth_bright_limb_angle), s = std::sin(p_.earth_bright_limb_angle);
  const double t = 1.0 - 2.0 * k;
  auto lit = [&](double x, double y) {
    const double u = x * c + y * s, v = -x * s + y * c;
    const double r2 = R * R - v * v;
    if (r2 <= 0.0 || u * u > r2) return false;
    return u >= t * std::sqrt(r2);
  };
  // For k >= 1/2 the lit region is convex: a pixel whose corners are all lit is wholly lit.
  if (k >= 0.5 && lit(x0, y0) && lit(x1, y0) && lit(x0, y1) && lit(x1, y1)) return 1.0;
  // Otherwise midpoint sampling on a 16 x 16 grid (area resolution 1/256 of a pixel).
  constexpr int kM = 16;
  int inside = 0;
  for (int a = 0; a < kM; ++a)
    for (int b = 0; b < kM; ++b) inside += lit(x0 + (b + 0.5) / kM, y0 + (a + 0.5) / kM) ? 1 : 0;
  return inside / double(kM * kM);
}

Integration::Integration() : acc_(kPixels), is_touched_(kPixels, 0) {
  for (auto& a : acc_) a.fill(0.0);
  touched_.reserve(kPixels);
}

void Integration::clear() {
  for (int32_t p : touched_) {
    acc_[p].fill(0.0);
    is_touched_[p] = 0;
  }
  touched_.clear();
  times_ = ClassTimes{};
}

void Integration::add(int pixel, const std::array<double, kClasses>& mu) {
  if (!is_touched_[pixel]) {
    is_touched_[pixel] = 1;
    touched_.push_back(pixel);  // capacity reserved for every pixel: never reallocates
  }
  for (int c = 0; c < kClasses; ++c) acc_[pixel][c] += mu[c];
}

namespace {

// Adds a Gaussian spot of `rate` x class weights w_c [s] (integral over the plane: rate * w_c counts) to the
// pixels it reaches; beyond 8 sigma the lost fraction is below 1e-15.
template <class Add>
void add_gaussian(double xc, double yc, double sigma, Add&& add) {
  const int reach = static_cast<int>(std::ceil(8.0 * sigma)) + 1;
  const int j0 = std::max(0, static_cast<int>(std::floor(xc)) - reach);
  const int j1 = std::min(kSide - 1, static_cast<int>(std::floor(xc)) + reach);
  const int i0 = std::max(0, static_cast<int>(std::floor(yc)) - reach);
  const int i1 = std::min(kSide - 1, static_cast<int>(std::floor(yc)) + reach);
  if (j0 > j1 || i0 > i1) return;  // wholly off the array
  std::array<double, kSide> fx{}, fy{};
  for (int j = j0; j <= j1; ++j) fx[j - j0] = gauss_fraction(j, j + 1.0, xc, sigma);
  for (int i = i0; i <= i1; ++i) fy[i - i0] = gauss_fraction(i, i + 1.0, yc, sigma);
  for (int i = i0; i <= i1; ++i)
    for (int j = j0; j <= j1; ++j) {
      const double f = fy[i - i0] * fx[j - j0];
      if (f > 0.0) add(i * kSide + j, f);
    }
}

}  // namespace

void Integration::add_step(const ArrayModel& m, const SpotInputs& in, double tau0, double tau1) {
  const ArrayParams& p = m.params();
  const ClassTimes ct = class_times(p.slot_time, p.counter_offset, tau0, tau1);
  for (int c = 0; c < kClasses; ++c) {
    times_.total[c] += ct.total[c];
    times_.on[c] += ct.on[c];
  }
  std::array<double, kClasses> mu{};
  if (in.uplink_flux > 0.0) {
    // Uplink: the square wave is 2 lambda_s while on and 0 while off (mean lambda_s, section 2.5).
    add_gaussian(in.uplink_x, in.uplink_y, p.uplink_sigma, [&](int pixel, double f) {
      for (int c = 0; c < kClasses; ++c) mu[c] = 2.0 * in.uplink_flux * f * ct.on[c];
      add(pixel, mu);
    });
  }
  if (in.downlink_flux > 0.0) {
    // Downlink: constant over a slot (section 3.2), so it enters every class by its duration.
    add_gaussian(in.downlink_x, in.downlink_y, p.downlink_sigma, [&](int pixel, double f) {
      for (int c = 0; c < kClasses; ++c) mu[c] = in.downlink_flux * f * ct.total[c];
      add(pixel, mu);
    });
  }
  const double R = 0.5 * p.earth_diameter;
  if (R > 0.0 && p.earth_flux > 0.0 && p.earth_phase > 0.0) {
    // Earth: tied to the uplink beam with a fixed offset (section 2.5.1), constant in time.
    const double xc = in.uplink_x + p.earth_offset_x, yc = in.uplink_y + p.earth_offset_y;
    if (!(xc + R < 0.0 || yc + R < 0.0 || xc - R > kSide || yc - R > kSide)) {
      const int j0 = std::max(0, static_cast<int>(std::floor(xc - R)));
      const int j1 = std::min(kSide - 1, static_cast<int>(std::floor(xc + R)));
      const int i0 = std::max(0, static_cast<int>(std::floor(yc - R)));
      const int i1 = std::min(kSide - 1, static_cast<int>(std::floor(yc + R)));
      for (int i = i0; i <= i1; ++i)
        for (int j = j0; j <= j1; ++j) {
          const double a = m.earth_coverage(i, j, xc, yc);
          if (!(a > 0.0)) continue;
          for (int c = 0; c < kClasses; ++c) mu[c] = p.earth_flux * a * ct.total[c];
          add(i * kSide + j, mu);
        }
    }
  }
}

PixelMeans Integration::means(const ArrayModel& m, int pixel) const {
  PixelMeans out;
  const double b = m.background(pixel);
  for (int c = 0; c < kClasses; ++c) out.n[c] = acc_[pixel][c] + b * times_.total[c];
  return out;
}

void Integration::draw(const ArrayModel& m, uint64_t frame, int pixel, double& U, double& V, double& S,
                       DrawCache& cache) const {
  const PixelMeans mu = means(m, pixel);
  Stream g(stream_key(m.params().seed, frame, static_cast<uint64_t>(pixel)));
  int64_t n[kClasses];
  for (int c = 0; c < kClasses; ++c) n[c] = static_cast<int64_t>(poisson(g, mu.n[c], cache.cls[c]));
  U = static_cast<double>(n[0] + n[1] - n[2] - n[3]);
  V = static_cast<double>(n[0] - n[1] + n[2] - n[3]);
  S = static_cast<double>(n[0] + n[1] + n[2] + n[3]);
}

void Integration::read_windows(const ArrayModel& m, uint64_t frame, const int32_t* x0, const int32_t* y0, double* U,
                               double* V, double* S) const {
  DrawCache cache;
  for (int k = 0; k < kWindows; ++k) {
    for (int i = 0; i < kWindowSide; ++i)
      for (int j = 0; j < kWindowSide; ++j) {
        const int o = kWindowPixels * k + kWindowSide * i + j;  // readout order
        if (x0[k] < 0) {
          U[o] = V[o] = S[o] = 0.0;
        } else {
          draw(m, frame, (y0[k] + i) * kSide + x0[k] + j, U[o], V[o], S[o], cache);
        }
      }
  }
}

double Integration::integrated_time() const {
  double t = 0.0;
  for (int c = 0; c < kClasses; ++c) t += times_.total[c];
  return t;
}

void Integration::save(std::vector<double>& out) const {
  for (int c = 0; c < kClasses; ++c) out.push_back(times_.total[c]);
  for (int c = 0; c < kClasses; ++c) out.push_back(times_.on[c]);
  out.push_back(static_cast<double>(touched_.size()));
  for (int32_t p : touched_) {
    out.push_back(static_cast<double>(p));
    for (int c = 0; c < kClasses; ++c) out.push_back(acc_[p][c]);
  }
}

bool Integration::restore(const double* data, size_t n) {
  clear();
  if (n < 2 * kClasses + 1) return false;
  for (int c = 0; c < kClasses; ++c) times_.total[c] = data[c];
  for (int c = 0; c < kClasses; ++c) times_.on[c] = data[kClasses + c];
  const double count = data[2 * kClasses];
  if (!(count >= 0.0 && count <= kPixels) || n != 2 * kClasses + 1 + static_cast<size_t>(count) * (1 + kClasses)) {
    clear();
    return false;
  }
  const double* q = data + 2 * kClasses + 1;
  for (size_t i = 0; i < static_cast<size_t>(count); ++i, q += 1 + kClasses) {
    const double pix = q[0];
    if (!(pix >= 0.0 && pix < kPixels) || pix != std::floor(pix)) {
      clear();
      return false;
    }
    std::array<double, kClasses> mu;
    for (int c = 0; c < kClasses; ++c) mu[c] = q[1 + c];
    add(static_cast<int>(pix), mu);
  }
  return true;
}

}  // namespace pysim::detector
