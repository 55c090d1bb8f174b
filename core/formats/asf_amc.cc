#include "core/formats/asf_amc.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <system_error>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/formats/text_lines.h"

namespace meshsteer {
namespace {

constexpr double kPi = 3.14159265358979323846;

// One entry of a rotation or root "order" sequence: axis 0..2, rotation or translation.
struct Dof {
  int axis = 0;
  bool rotation = true;
};

Eigen::Matrix3d AxisRotation(int axis, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

// Rotations applied in sequence order about fixed axes: R = R_n * ... * R_1.
Eigen::Matrix3d SequenceRotation(const std::vector<Dof>& dofs, const double* angles_rad) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (std::size_t k = 0; k < dofs.size(); ++k) {
    if (dofs[k].rotation) r = AxisRotation(dofs[k].axis, angles_rad[k]) * r;
  }
  return r;
}

struct Bone {
  std::string name;
  int parent = -1;  // bone index, -1 = the root
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  double length = 0.0;
  Eigen::Matrix3d c = Eigen::Matrix3d::Identity();  // from "axis"
  std::vector<Dof> dofs;
  int first_value = 0;  // index of this bone's values in a frame
  bool has_name = false, has_direction = false, has_length = false;
  std::uint64_t line = 0;
};

struct Skeleton {
  double length_unit = 1.0;  // ASF ":units length"
  bool has_length_unit = false;
  std::vector<Dof> root_order;
  Eigen::Matrix3d root_c = Eigen::Matrix3d::Identity();
  std::vector<Bone> bones;
  std::vector<int> order;  // bones, parents first
  int num_values = 0;      // AMC numbers per frame
};

// "XYZ" -> rotation axes in order; false unless a permutation-free string of X/Y/Z letters.
bool ParseAxisOrder(std::string_view s, std::vector<Dof>* order) {
  order->clear();
  if (s.empty() || s.size() > 3) return false;
  bool seen[3] = {false, false, false};
  for (char ch : s) {
    const int axis = (ch == 'X' || ch == 'x')   ? 0
                     : (ch == 'Y' || ch == 'y') ? 1
                     : (ch == 'Z' || ch == 'z') ? 2
                                                : -1;
    if (axis < 0 || seen[axis]) return false;
    seen[axis] = true;
    order->push_back({axis, true});
  }
  return true;
}

class AsfParser {
 public:
  AsfParser(std::string_view text, std::string file) : reader_(text), file_(std::move(file)) {}

  Skeleton Parse() {
    enum class Section { kNone, kUnits, kRoot, kBones, kHierarchy, kOther };
    Section section = Section::kNone;
    bool in_bone = false;
    bool in_hierarchy_block = false;
    bool have_root_order = false;
    bool angles_rad = false;
    Eigen::Vector3d root_orientation = Eigen::Vector3d::Zero();
    std::vector<Dof> root_axis = {{0, true}, {1, true}, {2, true}};
    std::vector<Eigen::Vector3d> axis_angles;  // per bone, ASF angle units
    std::vector<std::vector<Dof>> axis_orders;
    std::map<std::string, int> index;
    std::vector<bool> has_parent;
    std::string_view line;
    while (reader_.Next(&line)) {
      const std::string_view t = text::Trim(line);
      if (t.empty() || t[0] == '#') continue;
      const std::vector<std::string_view> w = text::SplitWhitespace(t);
      if (t[0] == ':') {
        if (in_bone) Fail("bone " + text::Quote(Current().name) + " lacks 'end'");
        if (w[0] == ":units") {
          section = Section::kUnits;
        } else if (w[0] == ":root") {
          section = Section::kRoot;
        } else if (w[0] == ":bonedata") {
          section = Section::kBones;
        } else if (w[0] == ":hierarchy") {
          section = Section::kHierarchy;
        } else {
          section = Section::kOther;  // :version, :name, :documentation, ...
        }
        continue;
      }
      switch (section) {
        case Section::kNone:
          Fail("expected an ASF section such as ':bonedata', found " + text::Quote(t));
        case Section::kOther:
          break;
        case Section::kUnits:
          if (w[0] == "length") {
            if (w.size() != 2 || !text::ParseDouble(w[1], &skeleton_.length_unit) ||
                !(skeleton_.length_unit > 0)) {
              Fail(":units length: expected a positive number");
            }
            skeleton_.has_length_unit = true;
          } else if (w[0] == "angle") {
            if (w.size() != 2 ||
                !(text::EqualsIgnoreCase(w[1], "deg") || text::EqualsIgnoreCase(w[1], "rad"))) {
              Fail(":units angle: expected deg or rad");
            }
            angles_rad = text::EqualsIgnoreCase(w[1], "rad");
          }
          break;
        case Section::kRoot:
          if (w[0] == "order") {
            skeleton_.root_order.clear();
            bool seen[6] = {false, false, false, false, false, false};
            for (std::size_t k = 1; k < w.size(); ++k) {
              const std::string_view d = w[k];
              const int axis = d.size() == 2 ? (d[1] == 'X' || d[1] == 'x')   ? 0
                                               : (d[1] == 'Y' || d[1] == 'y') ? 1
                                               : (d[1] == 'Z' || d[1] == 'z') ? 2
                                                                              : -1
                                             : -1;
              const bool rotation = d.size() == 2 && (d[0] == 'R' || d[0] == 'r');
              const bool translation = d.size() == 2 && (d[0] == 'T' || d[0] == 't');
              if (axis < 0 || !(rotation || translation) || seen[axis + 3 * rotation]) {
                Fail(":root order: expected TX TY TZ RX RY RZ, found " + text::Quote(d));
              }
              seen[axis + 3 * rotation] = true;
              skeleton_.root_order.push_back({axis, rotation});
            }
            have_root_order = true;
          } else if (w[0] == "axis") {
            if (w.size() != 2 || !ParseAxisOrder(w[1], &root_axis) || root_axis.size() != 3) {
              Fail(":root axis: expected an order such as XYZ");
            }
          } else if (w[0] == "orientation") {
            ParseVector(w, &root_orientation);
          } else if (w[0] == "position") {
            Eigen::Vector3d ignored;  // the AMC root values are absolute
            ParseVector(w, &ignored);
          }
          break;
        case Section::kBones:
          if (w[0] == "begin") {
            if (in_bone) Fail("'begin' inside a bone");
            in_bone = true;
            skeleton_.bones.emplace_back();
            Current().line = reader_.line_number();
            axis_angles.push_back(Eigen::Vector3d::Zero());
            axis_orders.push_back({{0, true}, {1, true}, {2, true}});
          } else if (!in_bone) {
            Fail("expected 'begin' of a bone, found " + text::Quote(t));
          } else if (w[0] == "end") {
            Bone& b = Current();
            if (!b.has_name || !b.has_direction || !b.has_length) {
              Fail("bone ending here lacks " + std::string(!b.has_name        ? "a name"
                                                           : !b.has_direction ? "a direction"
                                                                              : "a length"));
            }
            in_bone = false;
          } else if (w[0] == "name") {
            if (w.size() != 2) Fail("name: expected one word");
            const std::string name(w[1]);
            if (name == "root") Fail("a bone cannot be named 'root'");
            if (!index.emplace(name, static_cast<int>(skeleton_.bones.size()) - 1).second) {
              Fail("bone " + text::Quote(name) + " defined twice");
            }
            Current().name = name;
            Current().has_name = true;
          } else if (w[0] == "direction") {
            ParseVector(w, &Current().direction);
            const double n = Current().direction.norm();
            if (n > 0) Current().direction /= n;
            Current().has_direction = true;
          } else if (w[0] == "length") {
            if (w.size() != 2 || !text::ParseDouble(w[1], &Current().length) ||
                Current().length < 0) {
              Fail("length: expected a number >= 0");
            }
            Current().has_length = true;
          } else if (w[0] == "axis") {
            if (w.size() != 5 || !ParseAxisOrder(w[4], &axis_orders.back()) ||
                axis_orders.back().size() != 3) {
              Fail("axis: expected 'axis AX AY AZ ORDER' (ORDER such as XYZ)");
            }
            for (int k = 0; k < 3; ++k) {
              if (!text::ParseDouble(w[1 + k], &axis_angles.back()[k])) {
                Fail("axis: expected a number, found " + text::Quote(w[1 + k]));
              }
            }
          } else if (w[0] == "dof") {
            Current().dofs.clear();
            bool seen[3] = {false, false, false};
            for (std::size_t k = 1; k < w.size(); ++k) {
              const std::string_view d = w[k];
              const int axis = text::EqualsIgnoreCase(d, "rx")   ? 0
                               : text::EqualsIgnoreCase(d, "ry") ? 1
                               : text::EqualsIgnoreCase(d, "rz") ? 2
                                                                 : -1;
              if (axis < 0) {
                Fail("dof " + text::Quote(d) + " is not supported (only rx, ry, rz)");
              }
              if (seen[axis]) Fail("dof " + text::Quote(d) + " listed twice");
              seen[axis] = true;
              Current().dofs.push_back({axis, true});
            }
          }
          // id, limits (and their continuation lines), bodymass, cofmass, ...: not needed.
          break;
        case Section::kHierarchy:
          if (w[0] == "begin") {
            in_hierarchy_block = true;
            if (has_parent.empty()) has_parent.assign(skeleton_.bones.size(), false);
          } else if (w[0] == "end") {
            in_hierarchy_block = false;
          } else {
            if (!in_hierarchy_block) Fail("expected 'begin' of the hierarchy");
            const std::string parent_name(w[0]);
            int parent = -1;
            if (parent_name != "root") {
              const auto it = index.find(parent_name);
              if (it == index.end()) Fail("unknown bone " + text::Quote(parent_name));
              parent = it->second;
            }
            for (std::size_t k = 1; k < w.size(); ++k) {
              const auto it = index.find(std::string(w[k]));
              if (it == index.end()) Fail("unknown bone " + text::Quote(w[k]));
              if (has_parent[it->second]) {
                Fail("bone " + text::Quote(w[k]) + " has two parents");
              }
              has_parent[it->second] = true;
              skeleton_.bones[it->second].parent = parent;
            }
          }
          break;
      }
    }
    if (in_bone) Fail("file ends inside a bone (no 'end')");
    if (skeleton_.bones.empty()) {
      ThrowInputError(file_, "", "no :bonedata bones (is this an ASF file?)");
    }
    if (!have_root_order) {
      skeleton_.root_order = {{0, false}, {1, false}, {2, false}, {0, true}, {1, true}, {2, true}};
    }
    has_parent.resize(skeleton_.bones.size(), false);
    // Rotation matrices, value layout, and an order with parents first (no cycles).
    const double to_rad = angles_rad ? 1.0 : kPi / 180.0;
    {
      const Eigen::Vector3d a = root_orientation * to_rad;
      const double angles[3] = {a[root_axis[0].axis], a[root_axis[1].axis], a[root_axis[2].axis]};
      skeleton_.root_c = SequenceRotation(root_axis, angles);
    }
    skeleton_.num_values = static_cast<int>(skeleton_.root_order.size());
    std::vector<std::vector<int>> children(skeleton_.bones.size() + 1);  // [0] = root
    for (std::size_t b = 0; b < skeleton_.bones.size(); ++b) {
      Bone& bone = skeleton_.bones[b];
      if (!has_parent[b]) {
        ThrowInputError(file_, AtLine(bone.line),
                        "bone " + text::Quote(bone.name) + " is not in the :hierarchy");
      }
      const Eigen::Vector3d a = axis_angles[b] * to_rad;
      const std::vector<Dof>& o = axis_orders[b];
      const double angles[3] = {a[o[0].axis], a[o[1].axis], a[o[2].axis]};
      bone.c = SequenceRotation(o, angles);
      bone.first_value = skeleton_.num_values;
      skeleton_.num_values += static_cast<int>(bone.dofs.size());
      children[static_cast<std::size_t>(bone.parent + 1)].push_back(static_cast<int>(b));
    }
    std::vector<int> queue = children[0];
    for (std::size_t q = 0; q < queue.size(); ++q) {
      skeleton_.order.push_back(queue[q]);
      for (int c : children[static_cast<std::size_t>(queue[q] + 1)]) queue.push_back(c);
    }
    if (skeleton_.order.size() != skeleton_.bones.size()) {
      ThrowInputError(file_, "", "the :hierarchy has a cycle (some bones do not lead to root)");
    }
    return std::move(skeleton_);
  }

 private:
  [[noreturn]] void Fail(const std::string& message) const {
    ThrowInputError(file_, AtLine(reader_.line_number()), message);
  }
  Bone& Current() { return skeleton_.bones.back(); }
  void ParseVector(const std::vector<std::string_view>& w, Eigen::Vector3d* v) const {
    if (w.size() != 4) Fail(std::string(w[0]) + ": expected 3 numbers");
    for (int k = 0; k < 3; ++k) {
      if (!text::ParseDouble(w[1 + k], &(*v)[k])) {
        Fail(std::string(w[0]) + ": expected a number, found " + text::Quote(w[1 + k]));
      }
    }
  }

  text::LineReader reader_;
  std::string file_;
  Skeleton skeleton_;
};

}  // namespace

MarkerTrajectories ParseAsfAmc(std::string_view asf, const std::string& asf_name,
                               std::string_view amc, const std::string& amc_name,
                               const AmcReadOptions& options) {
  if (!(options.rate_hz > 0)) {
    ThrowInputError(amc_name, "",
                    "AMC files carry no frame rate: give one (--rate HZ, "
                    "MarkerReadOptions::rate_hz); CMU and HDM05 record at 120 Hz");
  }
  if (!(options.rate_hz >= text::kMinRateHz && options.rate_hz <= text::kMaxRateHz)) {
    ThrowInputError(amc_name, "",
                    "frame rate " + text::FormatDouble(options.rate_hz) + " Hz is out of range");
  }
  if (!(options.scale_m >= 0) || !std::isfinite(options.scale_m)) {
    ThrowInputError(amc_name, "", "skeleton scale must be a finite number >= 0");
  }
  const Skeleton skeleton = AsfParser(asf, asf_name).Parse();
  const int num_bones = static_cast<int>(skeleton.bones.size());
  std::map<std::string, int> index;  // -1 = root
  index.emplace("root", -1);
  for (int b = 0; b < num_bones; ++b) index.emplace(skeleton.bones[b].name, b);

  // AMC: frames of "NAME values..." lines.
  text::LineReader reader(amc);
  std::string_view line;
  bool radians = false;
  std::vector<double> values;  // frame-major, skeleton.num_values per frame
  std::vector<char> seen;      // per root/bone in the current frame
  std::int64_t frame_number = 0;
  std::uint64_t frame_line = 0;
  int num_frames = 0;
  const std::size_t per_frame = static_cast<std::size_t>(skeleton.num_values);
  auto finish_frame = [&] {
    if (num_frames == 0) return;
    for (int b = -1; b < num_bones; ++b) {
      const std::size_t count = b < 0 ? skeleton.root_order.size()
                                      : skeleton.bones[static_cast<std::size_t>(b)].dofs.size();
      if (count > 0 && !seen[static_cast<std::size_t>(b + 1)]) {
        ThrowInputError(amc_name, AtLine(frame_line),
                        "frame " + std::to_string(frame_number) + " has no values for " +
                            text::Quote(b < 0 ? std::string("root")
                                              : skeleton.bones[static_cast<std::size_t>(b)].name));
      }
    }
  };
  while (reader.Next(&line)) {
    const std::string_view t = text::Trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (t[0] == ':') {
      if (text::EqualsIgnoreCase(t, ":RADIANS")) radians = true;
      if (text::EqualsIgnoreCase(t, ":DEGREES")) radians = false;
      continue;
    }
    const std::vector<std::string_view> w = text::SplitWhitespace(t);
    std::int64_t n = 0;
    if (w.size() == 1 && text::ParseInt(w[0], &n)) {
      finish_frame();
      if (num_frames > 0 && n != frame_number + 1) {
        ThrowInputError(amc_name, AtLine(reader.line_number()),
                        "frame " + std::to_string(n) + " follows frame " +
                            std::to_string(frame_number) + " (expected consecutive numbers)");
      }
      frame_number = n;
      frame_line = reader.line_number();
      ++num_frames;
      text::CheckMarkerBudget(num_frames, num_bones + 1, amc_name);
      values.resize(values.size() + per_frame, 0.0);
      seen.assign(static_cast<std::size_t>(num_bones) + 1, 0);
      continue;
    }
    if (num_frames == 0) {
      ThrowInputError(amc_name, AtLine(reader.line_number()),
                      "expected a frame number before " + text::Quote(w[0]));
    }
    const auto it = index.find(std::string(w[0]));
    if (it == index.end()) {
      ThrowInputError(amc_name, AtLine(reader.line_number()),
                      "bone " + text::Quote(w[0]) + " is not in the skeleton " + asf_name);
    }
    const int b = it->second;
    const std::size_t count = b < 0 ? skeleton.root_order.size()
                                    : skeleton.bones[static_cast<std::size_t>(b)].dofs.size();
    const int first = b < 0 ? 0 : skeleton.bones[static_cast<std::size_t>(b)].first_value;
    if (seen[static_cast<std::size_t>(b + 1)]) {
      ThrowInputError(
          amc_name, AtLine(reader.line_number()),
          text::Quote(w[0]) + " appears twice in frame " + std::to_string(frame_number));
    }
    seen[static_cast<std::size_t>(b + 1)] = 1;
    if (w.size() != count + 1) {
      ThrowInputError(amc_name, AtLine(reader.line_number()),
                      text::Quote(w[0]) + ": expected " + std::to_string(count) +
                          " values (its dof), found " + std::to_string(w.size() - 1));
    }
    double* v = values.data() + (static_cast<std::size_t>(num_frames) - 1) * per_frame + first;
    for (std::size_t k = 0; k < count; ++k) {
      if (!text::ParseDouble(w[k + 1], &v[k])) {
        ThrowInputError(
            amc_name, AtLine(reader.line_number()),
            text::Quote(w[0]) + ": expected a finite number, found " + text::Quote(w[k + 1]));
      }
    }
    // Angles to radians now (translations of the root stay).
    const std::vector<Dof>& dofs =
        b < 0 ? skeleton.root_order : skeleton.bones[static_cast<std::size_t>(b)].dofs;
    for (std::size_t k = 0; k < count; ++k) {
      if (dofs[k].rotation && !radians) v[k] *= kPi / 180.0;
    }
  }
  finish_frame();
  if (num_frames == 0) ThrowInputError(amc_name, "", "no frames (is this an AMC file?)");

  const double scale = options.scale_m > 0 ? options.scale_m : 0.0254 / skeleton.length_unit;
  std::vector<std::string> names = {"root"};
  for (const Bone& b : skeleton.bones) names.push_back(b.name);
  MarkerTrajectories markers(names, num_frames, options.rate_hz);
  std::vector<Eigen::Matrix3d> world(static_cast<std::size_t>(num_bones));
  std::vector<Eigen::Vector3d> end(static_cast<std::size_t>(num_bones));
  for (int f = 0; f < num_frames; ++f) {
    const double* v = values.data() + static_cast<std::size_t>(f) * per_frame;
    Eigen::Vector3d root_position = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < skeleton.root_order.size(); ++k) {
      if (!skeleton.root_order[k].rotation) root_position[skeleton.root_order[k].axis] = v[k];
    }
    const Eigen::Matrix3d root_world =
        skeleton.root_c * SequenceRotation(skeleton.root_order, v) * skeleton.root_c.transpose();
    for (int b : skeleton.order) {
      const Bone& bone = skeleton.bones[static_cast<std::size_t>(b)];
      const Eigen::Matrix3d& parent_world =
          bone.parent < 0 ? root_world : world[static_cast<std::size_t>(bone.parent)];
      const Eigen::Vector3d& parent_end =
          bone.parent < 0 ? root_position : end[static_cast<std::size_t>(bone.parent)];
      world[static_cast<std::size_t>(b)] = parent_world * bone.c *
                                           SequenceRotation(bone.dofs, v + bone.first_value) *
                                           bone.c.transpose();
      end[static_cast<std::size_t>(b)] =
          parent_end + bone.length * (world[static_cast<std::size_t>(b)] * bone.direction);
    }
    auto set = [&](int marker, const Eigen::Vector3d& p_units) {
      const Eigen::Vector3d p = p_units * scale;
      if (!p.allFinite()) {
        ThrowInputError(amc_name, AtFrame(static_cast<std::uint64_t>(f) + 1),
                        "position of " + text::Quote(names[static_cast<std::size_t>(marker)]) +
                            " is not finite (values too large)");
      }
      markers.Set(f, marker, p);
    };
    set(0, root_position);
    for (int b = 0; b < num_bones; ++b) set(b + 1, end[static_cast<std::size_t>(b)]);
  }
  markers.description =
      "ASF/AMC '" + amc_name + "' with skeleton '" + asf_name + "': root + " +
      std::to_string(num_bones) + " bone ends = " + std::to_string(num_bones + 1) + " markers, " +
      std::to_string(num_frames) + " frames, " + text::FormatShort(options.rate_hz) +
      " Hz given (AMC stores none); axes as in the file; ";
  if (options.scale_m > 0) {
    markers.description += "1 unit = " + text::FormatShort(scale) + " m as given";
  } else {
    markers.description += "1 unit = 0.0254 / " + text::FormatShort(skeleton.length_unit) + " = " +
                           text::FormatShort(scale) + " m (ASF :units length" +
                           (skeleton.has_length_unit ? "" : " absent, taken as 1") +
                           ", lengths in inch / length as in CMU files)";
  }
  return markers;
}

MarkerTrajectories ReadAmc(const std::string& amc_path, const std::string& asf_path,
                           const AmcReadOptions& options) {
  const std::string asf = asf_path.empty() ? FindAsfForAmc(amc_path) : asf_path;
  return ParseAsfAmc(text::ReadTextFile(asf), asf, text::ReadTextFile(amc_path), amc_path, options);
}

std::string FindAsfForAmc(const std::string& amc_path) {
  const std::filesystem::path amc(amc_path);
  const std::string stem = amc.stem().string();
  const std::filesystem::path folder = amc.has_parent_path() ? amc.parent_path() : ".";
  std::string best;
  std::size_t best_length = 0;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::filesystem::path& p = it->path();
    if (!text::EqualsIgnoreCase(p.extension().string(), ".asf")) continue;
    const std::string s = p.stem().string();
    if (s.size() <= stem.size() && stem.compare(0, s.size(), s) == 0 && s.size() > best_length) {
      best = p.string();
      best_length = s.size();
    }
  }
  if (best.empty()) {
    ThrowInputError(amc_path, "",
                    "no .asf skeleton beside it whose name starts its name; give the ASF path "
                    "(MarkerReadOptions::asf_path)");
  }
  return best;
}

}  // namespace meshsteer
