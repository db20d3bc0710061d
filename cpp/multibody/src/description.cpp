#include "pysim/multibody/description.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <tuple>

namespace pysim::multibody {
namespace {

struct Entry {
  std::string key;
  std::vector<std::string> values;
  int line = 0;
};

struct RawBlock {
  std::string type;  // body, bushing, pointforce or an extra type
  int line = 0;
  std::vector<Entry> entries;  // entries[0] is the block's opening key (type = name)
};

std::string quote_values(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? " " : "") + v[i];
  return "'" + s + "'";
}

// Split one line (comment stripped) into `key = values...` entries. The token before each '=' is a key.
std::vector<Entry> split_line(const std::string& raw, int line, const std::string& source) {
  std::string text = raw.substr(0, raw.find('#'));
  std::string spaced;
  for (char c : text) {
    if (c == '=') {
      spaced += " = ";
    } else {
      spaced += c;
    }
  }
  std::istringstream is(spaced);
  std::vector<std::string> tok;
  for (std::string t; is >> t;) tok.push_back(t);
  std::vector<Entry> out;
  if (tok.empty()) return out;
  if (tok.size() == 1 && tok[0] != "=") {  // a bare block word such as `optics`
    out.push_back({tok[0], {}, line});
    return out;
  }
  size_t i = 0;
  while (i < tok.size()) {
    if (tok[i] == "=" || i + 1 >= tok.size() || tok[i + 1] != "=")
      throw DescriptionError(source, line,
                             "expected 'key = value ...' but found '" + tok[i] + "' at this position");
    Entry e{tok[i], {}, line};
    i += 2;
    while (i < tok.size() && !(i + 1 < tok.size() && tok[i + 1] == "=")) {
      if (tok[i] == "=") throw DescriptionError(source, line, "key '" + e.key + "': unexpected '='");
      e.values.push_back(tok[i]);
      ++i;
    }
    if (e.values.empty()) throw DescriptionError(source, line, "key '" + e.key + "' has no value");
    out.push_back(std::move(e));
  }
  return out;
}

double to_number(const std::string& s, const Entry& e, const std::string& source) {
  errno = 0;
  char* end = nullptr;
  const double x = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(x))
    throw DescriptionError(source, e.line,
                           "key '" + e.key + "' value '" + s + "': expected a finite number");
  return x;
}

std::vector<double> numbers(const Entry& e, const std::string& source, std::initializer_list<size_t> counts) {
  if (std::find(counts.begin(), counts.end(), e.values.size()) == counts.end()) {
    std::string expect;
    for (auto c : counts) expect += (expect.empty() ? "" : " or ") + std::to_string(c);
    throw DescriptionError(source, e.line,
                           "key '" + e.key + "' value " + quote_values(e.values) + ": expected " + expect +
                               " numbers but found " + std::to_string(e.values.size()));
  }
  std::vector<double> out;
  for (const auto& s : e.values) out.push_back(to_number(s, e, source));
  return out;
}

Vec3 vector3(const Entry& e, const std::string& source) {
  const auto v = numbers(e, source, {3});
  return Vec3(v[0], v[1], v[2]);
}

Vec3 unit3(const Entry& e, const std::string& source) {
  const Vec3 v = vector3(e, source);
  if (!(v.norm() > 1e-12))
    throw DescriptionError(source, e.line,
                           "key '" + e.key + "' value " + quote_values(e.values) + ": expected a non-zero vector");
  return v.normalized();
}

// A symmetric matrix from n*n (row-major) or n (diagonal) numbers; checked for symmetry.
template <int N>
Eigen::Matrix<double, N, N> symmetric(const Entry& e, const std::string& source) {
  const auto v = numbers(e, source, {static_cast<size_t>(N), static_cast<size_t>(N * N)});
  Eigen::Matrix<double, N, N> m = Eigen::Matrix<double, N, N>::Zero();
  if (v.size() == static_cast<size_t>(N)) {
    for (int i = 0; i < N; ++i) m(i, i) = v[static_cast<size_t>(i)];
  } else {
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) m(i, j) = v[static_cast<size_t>(N * i + j)];
  }
  const double scale = std::max(1.0, m.cwiseAbs().maxCoeff());
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    throw DescriptionError(source, e.line,
                           "key '" + e.key + "' value " + quote_values(e.values) + ": expected a symmetric matrix");
  return 0.5 * (m + m.transpose());
}

template <int N>
void require_psd(const Eigen::Matrix<double, N, N>& m, const Entry& e, const std::string& source) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(m);
  const double scale = std::max(1e-300, m.cwiseAbs().maxCoeff());
  if (es.eigenvalues().minCoeff() < -1e-12 * scale)
    throw DescriptionError(source, e.line,
                           "key '" + e.key + "' value " + quote_values(e.values) +
                               ": expected a positive semi-definite matrix (smallest eigenvalue " +
                               std::to_string(es.eigenvalues().minCoeff()) + ")");
}

const std::string& single(const Entry& e, const std::string& source) {
  if (e.values.size() != 1)
    throw DescriptionError(source, e.line,
                           "key '" + e.key + "' value " + quote_values(e.values) + ": expected one word");
  return e.values[0];
}

class BlockReader {
 public:
  BlockReader(const RawBlock& b, const std::string& source) : b_(b), source_(source), used_(b.entries.size()) {}
  const Entry* get(const std::string& key) {
    const Entry* found = nullptr;
    for (size_t i = 0; i < b_.entries.size(); ++i) {
      if (b_.entries[i].key != key) continue;
      if (found) throw DescriptionError(source_, b_.entries[i].line, "key '" + key + "' given twice in this block");
      found = &b_.entries[i];
      used_[i] = true;
    }
    return found;
  }
  const Entry& need(const std::string& key) {
    const Entry* e = get(key);
    if (!e)
      throw DescriptionError(source_, b_.line,
                             b_.type + " '" + name() + "': missing key '" + key + "'");
    return *e;
  }
  std::vector<const Entry*> all(const std::string& key) {
    std::vector<const Entry*> out;
    for (size_t i = 0; i < b_.entries.size(); ++i)
      if (b_.entries[i].key == key) {
        out.push_back(&b_.entries[i]);
        used_[i] = true;
      }
    return out;
  }
  std::string name() const { return b_.entries[0].values.empty() ? "" : b_.entries[0].values[0]; }
  void finish() {
    used_[0] = true;
    for (size_t i = 0; i < b_.entries.size(); ++i)
      if (!used_[i])
        throw DescriptionError(source_, b_.entries[i].line,
                               "unknown key '" + b_.entries[i].key + "' in " + b_.type + " '" + name() + "'");
  }

 private:
  const RawBlock& b_;
  const std::string& source_;
  std::vector<bool> used_;
};

bool is_ground(const std::string& s) { return s == "ground" || s == "$ground"; }

Body read_body(const RawBlock& rb, const std::string& source, const std::vector<Body>& previous) {
  BlockReader r(rb, source);
  Body b;
  b.line = rb.line;
  b.name = single(rb.entries[0], source);
  for (const auto& p : previous)
    if (p.name == b.name) throw DescriptionError(source, rb.line, "body '" + b.name + "' defined twice");
  const std::string& inb = single(r.need("inb"), source);
  const Entry& joint = r.need("joint");
  const std::string& jt = single(joint, source);
  bool prescribed = false;
  if (const Entry* p = r.get("prescribed")) {
    const auto v = numbers(*p, source, {1, 6});
    for (double x : v)
      if (x != 0.0 && x != 1.0)
        throw DescriptionError(source, p->line, "key 'prescribed' value " + quote_values(p->values) +
                                                    ": expected 0 or 1 per axis");
    const bool all1 = std::all_of(v.begin(), v.end(), [](double x) { return x == 1.0; });
    const bool all0 = std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0; });
    if (!all1 && !all0)
      throw DescriptionError(source, p->line, "key 'prescribed' value " + quote_values(p->values) +
                                                  ": partly prescribed joints are not supported");
    prescribed = all1;
  }
  if (is_ground(inb)) {
    if (!previous.empty())
      throw DescriptionError(source, rb.line, "body '" + b.name + "': only the first body may be attached to ground");
    if (!(jt == "free" || jt == "sixdof") || !prescribed)
      throw DescriptionError(source, joint.line,
                             "body '" + b.name + "' joint '" + jt +
                                 "': the base must be a free (sixdof) joint to ground with 'prescribed = 1'");
    b.joint = JointType::Prescribed;
    b.parent = -1;
  } else {
    if (previous.empty())
      throw DescriptionError(source, rb.line, "body '" + b.name + "': the first body must be attached to ground");
    b.parent = -1;
    for (size_t i = 0; i < previous.size(); ++i)
      if (previous[i].name == inb) b.parent = static_cast<int>(i);
    if (b.parent < 0)
      throw DescriptionError(source, rb.line,
                             "body '" + b.name + "' key 'inb' value '" + inb +
                                 "': no such body before this one (parents come before children)");
    if (prescribed)
      throw DescriptionError(source, rb.line, "body '" + b.name + "': only the base may be prescribed");
    if (jt == "pin") {
      b.joint = JointType::Pin;
    } else if (jt == "ujoint") {
      b.joint = JointType::UJoint;
    } else if (jt == "free" || jt == "sixdof") {
      b.joint = JointType::Free;
    } else {
      throw DescriptionError(source, joint.line,
                             "body '" + b.name + "' key 'joint' value '" + jt + "': expected pin, ujoint or free");
    }
  }

  const Entry& mass = r.need("mass");
  b.mass = numbers(mass, source, {1})[0];
  if (!(b.mass > 0.0))
    throw DescriptionError(source, mass.line,
                           "body '" + b.name + "' key 'mass' value '" + mass.values[0] + "': expected a positive mass");
  const Entry& inertia = r.need("inertia");
  b.inertia = symmetric<3>(inertia, source);
  {
    Eigen::SelfAdjointEigenSolver<Mat3> es(b.inertia);
    const Vec3 ev = es.eigenvalues();
    if (!(ev.minCoeff() > 0.0))
      throw DescriptionError(source, inertia.line,
                             "body '" + b.name + "' key 'inertia' value " + quote_values(inertia.values) +
                                 ": expected a positive definite inertia (smallest principal moment " +
                                 std::to_string(ev.minCoeff()) + ")");
    // A rigid body's principal moments obey the triangle inequality.
    const double tol = 1e-12 * ev.maxCoeff();
    if (ev[0] + ev[1] < ev[2] - tol || ev[0] + ev[2] < ev[1] - tol || ev[1] + ev[2] < ev[0] - tol)
      throw DescriptionError(source, inertia.line,
                             "body '" + b.name + "' key 'inertia' value " + quote_values(inertia.values) +
                                 ": principal moments violate the triangle inequality (not a rigid body)");
  }
  b.bodytojoint = vector3(r.need("bodytojoint"), source);
  b.inbtojoint = vector3(r.need("inbtojoint"), source);

  const auto pins = r.all("pin");
  const size_t npins = b.joint == JointType::Pin ? 1 : b.joint == JointType::UJoint ? 2 : 0;
  if (pins.size() != npins)
    throw DescriptionError(source, pins.empty() ? rb.line : pins.back()->line,
                           "body '" + b.name + "' joint '" + jt + "': expected " + std::to_string(npins) +
                               " 'pin' lines but found " + std::to_string(pins.size()));
  for (size_t k = 0; k < npins; ++k) b.axis[k] = unit3(*pins[k], source);
  if (npins == 2 && std::abs(b.axis[0].dot(b.axis[1])) > 1.0 - 1e-9)
    throw DescriptionError(source, pins[1]->line, "body '" + b.name + "': the two u-joint pins are parallel");

  for (const char* key : {"spring", "damping"}) {
    const Entry* e = r.get(key);
    if (!e) continue;
    if (npins == 0)
      throw DescriptionError(source, e->line,
                             "body '" + b.name + "' key '" + key + "': joint springs and dampers need a pin or "
                                                                   "ujoint (use a bushing for a free joint)");
    const auto v = numbers(*e, source, {npins});
    for (size_t k = 0; k < npins; ++k) {
      if (!(v[k] >= 0.0))
        throw DescriptionError(source, e->line,
                               "body '" + b.name + "' key '" + key + "' value " + quote_values(e->values) +
                                   ": expected non-negative values");
      (std::string(key) == "spring" ? b.spring : b.damping)[k] = v[k];
    }
  }
  r.finish();
  return b;
}

std::pair<int, int> read_bodies(BlockReader& r, const RawBlock& rb, const std::vector<Body>& bodies,
                                const std::string& source) {
  const Entry& e = r.need("bodies");
  if (e.values.size() != 2)
    throw DescriptionError(source, e.line,
                           "key 'bodies' value " + quote_values(e.values) + ": expected two body names");
  int idx[2] = {-1, -1};
  for (int k = 0; k < 2; ++k) {
    for (size_t i = 0; i < bodies.size(); ++i)
      if (bodies[i].name == e.values[static_cast<size_t>(k)]) idx[k] = static_cast<int>(i);
    if (idx[k] < 0)
      throw DescriptionError(source, e.line, "key 'bodies' value '" + e.values[static_cast<size_t>(k)] +
                                                 "': no such body");
  }
  if (idx[0] == idx[1])
    throw DescriptionError(source, e.line,
                           rb.type + " '" + r.name() + "' key 'bodies': expected two different bodies");
  return {idx[0], idx[1]};
}

}  // namespace

std::vector<double> parse_numbers(const ExtraBlock::Entry& entry, const std::string& source, size_t expected_count) {
  Entry e{entry.key, entry.values, entry.line};
  return numbers(e, source, {expected_count});
}

Model parse_description(const std::string& text, const std::string& source,
                        const std::vector<std::string>& extra_block_types) {
  std::vector<RawBlock> blocks;
  std::istringstream is(text);
  std::string raw;
  int line = 0;
  while (std::getline(is, raw)) {
    ++line;
    auto entries = split_line(raw, line, source);
    if (entries.empty()) continue;
    const std::string& first = entries[0].key;
    const bool extra =
        std::find(extra_block_types.begin(), extra_block_types.end(), first) != extra_block_types.end();
    if (first == "body" || first == "bushing" || first == "pointforce" || extra) {
      blocks.push_back({first, line, {}});
    } else if (blocks.empty()) {
      throw DescriptionError(source, line,
                             "key '" + first + "' outside a block: a description starts with 'body = <name> ...'");
    }
    for (auto& e : entries) blocks.back().entries.push_back(std::move(e));
  }
  if (blocks.empty()) throw DescriptionError(source, line, "no bodies in the description");

  std::vector<Body> bodies;
  std::vector<Bushing> bushings;
  std::vector<PointForce> forces;
  std::vector<ExtraBlock> extra;
  for (const RawBlock& rb : blocks) {
    if (rb.type == "body") {
      if (!bushings.empty() || !forces.empty())
        throw DescriptionError(source, rb.line, "bodies must come before bushings and point forces");
      bodies.push_back(read_body(rb, source, bodies));
    } else if (rb.type == "bushing") {
      BlockReader r(rb, source);
      Bushing b;
      b.line = rb.line;
      b.name = single(rb.entries[0], source);
      std::tie(b.body_a, b.body_b) = read_bodies(r, rb, bodies, source);
      b.location_a = vector3(r.need("location"), source);
      const Entry& k = r.need("stiffness");
      b.stiffness = symmetric<6>(k, source);
      require_psd<6>(b.stiffness, k, source);
      if (const Entry* d = r.get("damping")) {
        b.damping = symmetric<6>(*d, source);
        require_psd<6>(b.damping, *d, source);
      }
      r.finish();
      bushings.push_back(b);
    } else if (rb.type == "pointforce") {
      BlockReader r(rb, source);
      PointForce f;
      f.line = rb.line;
      f.name = single(rb.entries[0], source);
      std::tie(f.body_a, f.body_b) = read_bodies(r, rb, bodies, source);
      f.location_a = vector3(r.need("location"), source);
      f.direction_a = unit3(r.need("direction"), source);
      r.finish();
      forces.push_back(f);
    } else {
      ExtraBlock x;
      x.type = rb.type;
      x.line = rb.line;
      if (!rb.entries[0].values.empty()) x.name = single(rb.entries[0], source);
      for (size_t i = 1; i < rb.entries.size(); ++i)
        x.entries.push_back({rb.entries[i].key, rb.entries[i].values, rb.entries[i].line});
      extra.push_back(std::move(x));
    }
  }
  if (bodies.empty()) throw DescriptionError(source, blocks.front().line, "no bodies in the description");
  return Model(source, std::move(bodies), std::move(bushings), std::move(forces), std::move(extra));
}

Model load_description(const std::string& path, const std::vector<std::string>& extra_block_types) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw DescriptionError(path, 0, "cannot open the description file");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw DescriptionError(path, 0, "cannot read the description file");
  return parse_description(ss.str(), path, extra_block_types);
}

}  // namespace pysim::multibody
