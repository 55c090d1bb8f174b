#include "calib/anipose_io.h"

#include <Eigen/Geometry>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"

namespace meshsteer::calib {
namespace {

// A TOML value of the subset: a string, a number, a boolean or an array of values.
struct Value {
  enum Kind { kString, kNumber, kBool, kArray } kind = kNumber;
  std::string text;
  double number = 0;
  bool boolean = false;
  std::vector<Value> items;
  int line = 0;
};

class Parser {
 public:
  Parser(const std::string& path, const std::string& text, int line) : path_(path), s_(text), line_(line) {}

  Value Parse() {
    Value v = ParseValue();
    Skip();
    if (i_ < s_.size()) Fail("unexpected '" + s_.substr(i_, 10) + "' after the value");
    return v;
  }

 private:
  [[noreturn]] void Fail(const std::string& why) { ThrowInputError(path_, AtLine(line_), why); }
  void Skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  Value ParseValue() {
    Skip();
    if (i_ >= s_.size()) Fail("missing value");
    Value v;
    v.line = line_;
    const char c = s_[i_];
    if (c == '[') {
      v.kind = Value::kArray;
      ++i_;
      for (;;) {
        Skip();
        if (i_ >= s_.size()) Fail("unterminated array");
        if (s_[i_] == ']') {
          ++i_;
          break;
        }
        v.items.push_back(ParseValue());
        Skip();
        if (i_ < s_.size() && s_[i_] == ',') ++i_;
        else if (i_ < s_.size() && s_[i_] != ']') Fail("expected ',' or ']' in an array");
        if (v.items.size() > 10000) Fail("array too long");
      }
    } else if (c == '"' || c == '\'') {
      v.kind = Value::kString;
      const std::size_t end = s_.find(c, i_ + 1);
      if (end == std::string::npos) Fail("unterminated string");
      v.text = s_.substr(i_ + 1, end - i_ - 1);
      i_ = end + 1;
    } else if (s_.compare(i_, 4, "true") == 0) {
      v.kind = Value::kBool, v.boolean = true, i_ += 4;
    } else if (s_.compare(i_, 5, "false") == 0) {
      v.kind = Value::kBool, v.boolean = false, i_ += 5;
    } else {
      const char* start = s_.c_str() + i_;
      char* end = nullptr;
      errno = 0;
      v.number = std::strtod(start, &end);
      if (end == start || errno != 0) Fail("expected a value, found '" + s_.substr(i_, 10) + "'");
      i_ += static_cast<std::size_t>(end - start);
    }
    return v;
  }
  std::string path_;
  std::string s_;
  std::size_t i_ = 0;
  int line_;
};

using Table = std::map<std::string, Value>;

std::string StripComment(const std::string& line) {
  bool in_string = false;
  char quote = 0;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (in_string) {
      if (c == quote) in_string = false;
    } else if (c == '"' || c == '\'') {
      in_string = true, quote = c;
    } else if (c == '#') {
      return line.substr(0, i);
    }
  }
  return line;
}

std::string Trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

// Numbers of an array (flattened one level if `rows` > 0: rows x cols).
std::vector<double> Numbers(const std::string& path, const std::string& where, const Table& t,
                            const std::string& key, int rows, int cols) {
  auto it = t.find(key);
  if (it == t.end()) ThrowInputError(path, where, "missing '" + key + "'");
  const Value& v = it->second;
  std::vector<double> out;
  auto expect = [&](bool ok) {
    if (!ok) {
      std::ostringstream s;
      s << "'" << key << "' must be ";
      if (rows > 0) s << "a " << rows << " x " << cols << " array of numbers";
      else s << "an array of " << cols << " numbers";
      ThrowInputError(path, AtLine(v.line), s.str());
    }
  };
  expect(v.kind == Value::kArray);
  if (rows > 0) {
    expect(static_cast<int>(v.items.size()) == rows);
    for (const Value& r : v.items) {
      expect(r.kind == Value::kArray && static_cast<int>(r.items.size()) == cols);
      for (const Value& x : r.items) {
        expect(x.kind == Value::kNumber);
        out.push_back(x.number);
      }
    }
  } else {
    expect(static_cast<int>(v.items.size()) == cols);
    for (const Value& x : v.items) {
      expect(x.kind == Value::kNumber);
      out.push_back(x.number);
    }
  }
  for (double x : out)
    if (!std::isfinite(x)) ThrowInputError(path, AtLine(v.line), "'" + key + "' holds a value that is not finite");
  return out;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  std::string t = s.str();
  if (t.find_first_of(".eE") == std::string::npos && t.find("n") == std::string::npos) t += ".0";
  return t;
}

}  // namespace

CameraRig ReadAniposeToml(const std::string& path, double units_per_metre) {
  if (!(units_per_metre > 0)) ThrowInputError(path, "", "units_per_metre must be positive");
  std::ifstream in(path);
  if (!in) ThrowInputError(path, "", "cannot open calibration file");
  std::vector<std::pair<std::string, Table>> tables;
  std::string line, pending;
  int n = 0, pending_line = 0;
  std::string pending_key;
  Table* current = nullptr;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string l = Trim(StripComment(line));
    if (!pending_key.empty()) {  // a multi-line array continues
      pending += " " + l;
    } else {
      if (l.empty()) continue;
      if (l.front() == '[' && l.find('=') == std::string::npos) {
        if (l.back() != ']' || l.size() < 3) ThrowInputError(path, AtLine(n), "malformed table header");
        tables.emplace_back(Trim(l.substr(1, l.size() - 2)), Table());
        current = &tables.back().second;
        continue;
      }
      const std::size_t eq = l.find('=');
      if (eq == std::string::npos) ThrowInputError(path, AtLine(n), "expected 'key = value'");
      if (!current) ThrowInputError(path, AtLine(n), "key outside any [table]");
      pending_key = Trim(l.substr(0, eq));
      if (pending_key.size() >= 2 && pending_key.front() == '"') pending_key = pending_key.substr(1, pending_key.size() - 2);
      pending = l.substr(eq + 1);
      pending_line = n;
    }
    int depth = 0;
    for (char c : pending) depth += (c == '[') - (c == ']');
    if (depth > 0) continue;
    (*current)[pending_key] = Parser(path, pending, pending_line).Parse();
    pending_key.clear();
  }
  if (!pending_key.empty()) ThrowInputError(path, AtLine(pending_line), "unterminated array");
  CameraRig rig;
  for (const auto& [name, t] : tables) {
    if (name == "metadata") continue;
    const std::string where = "[" + name + "]";
    RigCamera rc;
    auto nm = t.find("name");
    rc.name = nm != t.end() && nm->second.kind == Value::kString ? nm->second.text : name;
    if (nm != t.end() && nm->second.kind == Value::kNumber) rc.name = Num(nm->second.number);
    auto fe = t.find("fisheye");
    if (fe != t.end() && fe->second.kind == Value::kBool && fe->second.boolean)
      ThrowInputError(path, where, "fisheye cameras are not supported (radial-tangential model only)");
    const std::vector<double> size = Numbers(path, where, t, "size", 0, 2);
    const std::vector<double> m = Numbers(path, where, t, "matrix", 3, 3);
    auto dt = t.find("distortions");
    if (dt == t.end()) ThrowInputError(path, where, "missing 'distortions'");
    std::vector<double> d;
    for (const Value& x : dt->second.items) {
      if (x.kind != Value::kNumber) ThrowInputError(path, AtLine(x.line), "'distortions' must hold numbers");
      d.push_back(x.number);
    }
    if (dt->second.kind != Value::kArray || d.empty() || d.size() > 5)
      ThrowInputError(path, where, "'distortions' must be an array of 1 to 5 numbers (k1 k2 p1 p2 k3)");
    d.resize(5, 0.0);
    const std::vector<double> r = Numbers(path, where, t, "rotation", 0, 3);
    const std::vector<double> tr = Numbers(path, where, t, "translation", 0, 3);
    Eigen::Matrix3d k;
    k << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
    rc.camera = Camera::FromOpenCv(static_cast<int>(size[0]), static_cast<int>(size[1]), k,
                                   Eigen::Map<const Eigen::Matrix<double, 5, 1>>(d.data()));
    const std::string why = rc.camera.Validate();
    if (!why.empty()) ThrowInputError(path, where + " '" + rc.name + "'", why);
    const Eigen::Vector3d rv(r[0], r[1], r[2]);
    const double angle = rv.norm();
    const Eigen::Quaterniond q = angle < 1e-15 ? Eigen::Quaterniond::Identity()
                                               : Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv / angle));
    rc.cam_from_world = Rigid3(q, Eigen::Vector3d(tr[0], tr[1], tr[2]) / units_per_metre);
    for (const RigCamera& o : rig.cameras)
      if (o.name == rc.name) ThrowInputError(path, where, "duplicate camera name '" + rc.name + "'");
    rig.cameras.push_back(rc);
  }
  if (rig.cameras.empty()) ThrowInputError(path, "", "no camera tables ([cam_0], ...)");
  return rig;
}

void WriteAniposeToml(const std::string& path, const CameraRig& rig, double units_per_metre,
                      double error_px) {
  if (!(units_per_metre > 0)) ThrowInputError(path, "", "units_per_metre must be positive");
  std::ostringstream s;
  for (int c = 0; c < rig.num_cameras(); ++c) {
    const RigCamera& rc = rig.cameras[c];
    const Camera& cam = rc.camera;
    const Eigen::AngleAxisd aa(rc.cam_from_world.rotation.normalized());
    const Eigen::Vector3d rv = aa.angle() * aa.axis();
    const Eigen::Vector3d t = rc.cam_from_world.translation * units_per_metre;
    std::string name = rc.name;
    for (char& ch : name) if (ch == '"' || ch == '\\') ch = '_';
    s << "[cam_" << c << "]\n"
      << "name = \"" << name << "\"\n"
      << "size = [ " << cam.width_px() << ", " << cam.height_px() << ",]\n"
      << "matrix = [ [ " << Num(cam.fx()) << ", 0.0, " << Num(cam.cx()) << ",], [ 0.0, "
      << Num(cam.fy()) << ", " << Num(cam.cy()) << ",], [ 0.0, 0.0, 1.0,],]\n"
      << "distortions = [";
    for (int i = 0; i < 5; ++i) s << " " << Num(cam.Distortion()[i]) << ",";
    s << "]\nrotation = [ " << Num(rv[0]) << ", " << Num(rv[1]) << ", " << Num(rv[2]) << ",]\n"
      << "translation = [ " << Num(t[0]) << ", " << Num(t[1]) << ", " << Num(t[2]) << ",]\n"
      << "fisheye = false\n\n";
  }
  s << "[metadata]\nadjusted = false\nerror = " << Num(error_px) << "\n";
  AtomicOutputFile out(path);
  out.stream() << s.str();
  out.Commit();
}

}  // namespace meshsteer::calib
