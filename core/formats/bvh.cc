#include "core/formats/bvh.h"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/formats/text_lines.h"

namespace meshsteer {
namespace {

constexpr int kMaxDepth = 1000;
constexpr int kMaxChannelsPerJoint = 6;
constexpr double kPi = 3.14159265358979323846;

enum class Channel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

bool ParseChannel(std::string_view s, Channel* c) {
  static const std::pair<const char*, Channel> kNames[] = {
      {"Xposition", Channel::kXposition}, {"Yposition", Channel::kYposition},
      {"Zposition", Channel::kZposition}, {"Xrotation", Channel::kXrotation},
      {"Yrotation", Channel::kYrotation}, {"Zrotation", Channel::kZrotation}};
  for (const auto& [name, channel] : kNames) {
    if (text::EqualsIgnoreCase(s, name)) {
      *c = channel;
      return true;
    }
  }
  return false;
}

// A ROOT, JOINT or End Site, in file order (parents before children).
struct Node {
  std::string name;
  int parent = -1;
  bool end_site = false;
  bool has_offset = false;
  bool has_channels = false;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<Channel> channels;
  int first_channel = 0;  // index of channels[0] in a frame's numbers
  std::uint64_t line = 0;
};

struct Token {
  std::string_view text;
  std::uint64_t line;
};

class HierarchyParser {
 public:
  HierarchyParser(std::vector<Token> tokens, std::string file)
      : tokens_(std::move(tokens)), file_(std::move(file)) {}

  // Parses HIERARCHY ... up to the end of the tokens (the MOTION line is not among them).
  void Parse(std::uint64_t motion_line) {
    if (tokens_.empty() || !text::EqualsIgnoreCase(tokens_[0].text, "HIERARCHY")) {
      ThrowInputError(file_, AtLine(tokens_.empty() ? motion_line : tokens_[0].line),
                      "not a BVH file: expected 'HIERARCHY', found " +
                          (tokens_.empty() ? std::string("MOTION") : text::Quote(tokens_[0].text)));
    }
    i_ = 1;
    while (i_ < tokens_.size()) {
      const Token& t = tokens_[i_];
      if (stack_.empty()) {
        if (!text::EqualsIgnoreCase(t.text, "ROOT")) {
          Fail(t, "expected ROOT or MOTION, found " + text::Quote(t.text));
        }
        OpenJoint(/*end_site=*/false);
        continue;
      }
      Node& cur = nodes_[stack_.back()];
      if (text::EqualsIgnoreCase(t.text, "OFFSET")) {
        if (cur.has_offset) Fail(t, "second OFFSET for " + text::Quote(cur.name));
        for (int k = 0; k < 3; ++k) {
          const std::size_t j = i_ + 1 + static_cast<std::size_t>(k);
          if (j >= tokens_.size() || !text::ParseDouble(tokens_[j].text, &cur.offset[k])) {
            Fail(t, "OFFSET needs 3 finite numbers" +
                        (j < tokens_.size() ? ", found " + text::Quote(tokens_[j].text)
                                            : std::string(" (file ends)")));
          }
        }
        cur.has_offset = true;
        i_ += 4;
      } else if (text::EqualsIgnoreCase(t.text, "CHANNELS")) {
        if (cur.end_site) Fail(t, "an End Site has no CHANNELS");
        if (cur.has_channels) Fail(t, "second CHANNELS for " + text::Quote(cur.name));
        std::int64_t n = -1;
        if (i_ + 1 >= tokens_.size() || !text::ParseInt(tokens_[i_ + 1].text, &n) || n < 0 ||
            n > kMaxChannelsPerJoint) {
          Fail(t, "CHANNELS: expected a channel count 0..6" +
                      (i_ + 1 < tokens_.size() ? ", found " + text::Quote(tokens_[i_ + 1].text)
                                               : std::string()));
        }
        cur.first_channel = num_channels_;
        for (std::int64_t k = 0; k < n; ++k) {
          const std::size_t j = i_ + 2 + static_cast<std::size_t>(k);
          Channel c;
          if (j >= tokens_.size() || !ParseChannel(tokens_[j].text, &c)) {
            Fail(t, "CHANNELS " + std::to_string(n) + " lists only " + std::to_string(k) +
                        " channel names" +
                        (j < tokens_.size() ? " (then " + text::Quote(tokens_[j].text) + ")"
                                            : std::string()) +
                        "; expected Xposition ... Zrotation");
          }
          for (Channel seen : cur.channels) {
            if (seen == c) Fail(t, "channel " + text::Quote(tokens_[j].text) + " listed twice");
          }
          cur.channels.push_back(c);
        }
        cur.has_channels = true;
        num_channels_ += static_cast<int>(n);
        i_ += 2 + static_cast<std::size_t>(n);
      } else if (text::EqualsIgnoreCase(t.text, "JOINT")) {
        if (cur.end_site) Fail(t, "a JOINT inside an End Site");
        OpenJoint(/*end_site=*/false);
      } else if (text::EqualsIgnoreCase(t.text, "End")) {
        if (cur.end_site) Fail(t, "an End Site inside an End Site");
        if (i_ + 1 >= tokens_.size() || !text::EqualsIgnoreCase(tokens_[i_ + 1].text, "Site")) {
          Fail(t, "expected 'End Site'");
        }
        ++i_;  // OpenJoint skips "Site" as the keyword
        OpenJoint(/*end_site=*/true);
      } else if (t.text == "}") {
        if (!cur.has_offset) {
          ThrowInputError(file_, AtLine(cur.line), text::Quote(cur.name) + " has no OFFSET");
        }
        stack_.pop_back();
        ++i_;
      } else {
        Fail(t, "unexpected " + text::Quote(t.text) + " in " + text::Quote(cur.name) +
                    " (expected OFFSET, CHANNELS, JOINT, End Site or })");
      }
    }
    if (!stack_.empty()) {
      const Node& open = nodes_[stack_.back()];
      ThrowInputError(file_, AtLine(motion_line),
                      "missing '}' of " + text::Quote(open.name) + " (opened on line " +
                          std::to_string(open.line) + ")");
    }
    if (nodes_.empty()) ThrowInputError(file_, AtLine(motion_line), "no ROOT before MOTION");
  }

  std::vector<Node>& nodes() { return nodes_; }
  int num_channels() const { return num_channels_; }
  int max_depth() const { return max_depth_; }

 private:
  [[noreturn]] void Fail(const Token& t, const std::string& message) const {
    ThrowInputError(file_, AtLine(t.line), message);
  }

  // At ROOT / JOINT / (End) Site: reads the name and the opening brace, pushes the node.
  void OpenJoint(bool end_site) {
    const Token& keyword = tokens_[i_++];
    Node node;
    node.end_site = end_site;
    node.line = keyword.line;
    node.parent = stack_.empty() ? -1 : stack_.back();
    if (end_site) {
      node.name = nodes_[node.parent].name + "_end";
    } else {
      // The name is the rest of the keyword's line (up to a '{').
      while (i_ < tokens_.size() && tokens_[i_].line == keyword.line && tokens_[i_].text != "{") {
        if (!node.name.empty()) node.name += ' ';
        node.name += tokens_[i_++].text;
      }
      if (node.name.empty()) Fail(keyword, text::Quote(keyword.text) + " without a name");
    }
    if (i_ >= tokens_.size() || tokens_[i_].text != "{") {
      Fail(i_ < tokens_.size() ? tokens_[i_] : keyword,
           "expected '{' after " + text::Quote(node.name));
    }
    ++i_;
    if (static_cast<int>(stack_.size()) >= kMaxDepth) {
      Fail(keyword, "nesting deeper than " + std::to_string(kMaxDepth) + " levels");
    }
    nodes_.push_back(std::move(node));
    stack_.push_back(static_cast<int>(nodes_.size()) - 1);
    max_depth_ = std::max(max_depth_, static_cast<int>(stack_.size()));
  }

  std::vector<Token> tokens_;
  std::string file_;
  std::size_t i_ = 0;
  std::vector<Node> nodes_;
  std::vector<int> stack_;
  int num_channels_ = 0;
  int max_depth_ = 0;
};

// World positions (file units) of all nodes for one frame; `values` holds num_channels numbers,
// or is null for the rest pose (all channels zero).
void ForwardKinematics(const std::vector<Node>& nodes, const double* values,
                       std::vector<Eigen::Matrix3d>* world_rotation,
                       std::vector<Eigen::Vector3d>* world_position) {
  world_rotation->resize(nodes.size());
  world_position->resize(nodes.size());
  for (std::size_t j = 0; j < nodes.size(); ++j) {
    const Node& node = nodes[j];
    Eigen::Vector3d translation = node.offset;
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    for (std::size_t k = 0; k < node.channels.size(); ++k) {
      const double v = values ? values[node.first_channel + static_cast<int>(k)] : 0.0;
      switch (node.channels[k]) {
        case Channel::kXposition:
          translation.x() += v;
          break;
        case Channel::kYposition:
          translation.y() += v;
          break;
        case Channel::kZposition:
          translation.z() += v;
          break;
        case Channel::kXrotation:
          rotation = rotation * Eigen::AngleAxisd(v * kPi / 180.0, Eigen::Vector3d::UnitX());
          break;
        case Channel::kYrotation:
          rotation = rotation * Eigen::AngleAxisd(v * kPi / 180.0, Eigen::Vector3d::UnitY());
          break;
        case Channel::kZrotation:
          rotation = rotation * Eigen::AngleAxisd(v * kPi / 180.0, Eigen::Vector3d::UnitZ());
          break;
      }
    }
    if (node.parent < 0) {
      (*world_rotation)[j] = rotation;
      (*world_position)[j] = translation;
    } else {
      const Eigen::Matrix3d& parent_rotation = (*world_rotation)[node.parent];
      (*world_rotation)[j] = parent_rotation * rotation;
      (*world_position)[j] = parent_rotation * translation + (*world_position)[node.parent];
    }
  }
}

}  // namespace

double GuessBvhScale(double rest_size_units, std::string* unit_name) {
  struct Unit {
    double metres;
    const char* name;
  };
  static const Unit kUnits[] = {{1.0, "m"},
                                {0.01, "cm"},
                                {0.001, "mm"},
                                {0.0254, "inch"},
                                {0.0254 / 0.45, "CMU unit (inch/0.45)"}};
  constexpr double kHumanSizeM = 1.7;
  if (!(rest_size_units > 0) || !std::isfinite(rest_size_units)) {
    if (unit_name) *unit_name = "m (skeleton has no extent to judge by)";
    return 1.0;
  }
  const Unit* best = &kUnits[0];
  double best_error = std::numeric_limits<double>::infinity();
  for (const Unit& u : kUnits) {
    const double error = std::abs(std::log(rest_size_units * u.metres / kHumanSizeM));
    if (error < best_error) {
      best_error = error;
      best = &u;
    }
  }
  if (unit_name) *unit_name = best->name;
  return best->metres;
}

MarkerTrajectories ParseBvh(std::string_view contents, const std::string& file,
                            const BvhReadOptions& options, BvhInfo* info) {
  if (!(options.scale_m >= 0) || !std::isfinite(options.scale_m)) {
    ThrowInputError(file, "",
                    "skeleton scale " + text::FormatDouble(options.scale_m) +
                        " m per unit is not a finite number >= 0");
  }
  // Tokens of the hierarchy, up to the MOTION line.
  text::LineReader reader(contents);
  std::string_view line;
  std::vector<Token> tokens;
  bool have_motion = false;
  while (reader.Next(&line)) {
    const std::vector<std::string_view> words = text::SplitWhitespace(line);
    if (!words.empty() && text::EqualsIgnoreCase(words[0], "MOTION")) {
      have_motion = true;
      break;
    }
    for (std::string_view w : words) tokens.push_back({w, reader.line_number()});
  }
  if (!have_motion) {
    ThrowInputError(file, AtLine(reader.line_number()), "file ends without a MOTION section");
  }
  const std::uint64_t motion_line = reader.line_number();
  HierarchyParser parser(std::move(tokens), file);
  parser.Parse(motion_line);
  std::vector<Node>& nodes = parser.nodes();
  const int num_channels = parser.num_channels();
  if (num_channels == 0) {
    ThrowInputError(file, AtLine(motion_line), "the hierarchy has no CHANNELS: nothing moves");
  }

  // MOTION header.
  auto next_non_blank = [&](const char* what) {
    while (reader.Next(&line)) {
      if (!text::IsBlank(line)) return text::Trim(line);
    }
    ThrowInputError(file, AtLine(reader.line_number() + 1),
                    std::string("file ends early: expected ") + what);
  };
  std::string_view l = next_non_blank("'Frames: N'");
  const std::uint64_t frames_line = reader.line_number();
  std::int64_t declared_frames = -1;
  if (!text::StartsWithIgnoreCase(l, "Frames:") || !text::ParseInt(l.substr(7), &declared_frames) ||
      declared_frames < 0 || declared_frames > std::numeric_limits<int>::max()) {
    ThrowInputError(file, AtLine(frames_line),
                    "expected 'Frames: N' (N >= 0), found " + text::Quote(l));
  }
  l = next_non_blank("'Frame Time: SECONDS'");
  const std::uint64_t frame_time_line = reader.line_number();
  double frame_time = 0.0;
  std::string_view rest;
  if (text::StartsWithIgnoreCase(l, "Frame Time:")) {
    rest = l.substr(11);
  } else if (text::StartsWithIgnoreCase(l, "FrameTime:")) {
    rest = l.substr(10);
  }
  if (rest.empty() || !text::ParseDouble(rest, &frame_time) || !(frame_time > 0) ||
      !(1.0 / frame_time >= text::kMinRateHz && 1.0 / frame_time <= text::kMaxRateHz)) {
    ThrowInputError(file, AtLine(frame_time_line),
                    "expected 'Frame Time: SECONDS' with a frame rate between " +
                        text::FormatDouble(text::kMinRateHz) + " and " +
                        text::FormatDouble(text::kMaxRateHz) + " Hz, found " + text::Quote(l));
  }
  const double rate_hz = text::SnapRateHz(1.0 / frame_time);

  // Frame lines: count them before allocating anything per frame.
  std::vector<std::pair<std::string_view, std::uint64_t>> frame_lines;
  while (reader.Next(&line)) {
    if (text::IsBlank(line)) continue;
    if (static_cast<std::int64_t>(frame_lines.size()) >= declared_frames) {
      ThrowInputError(file, AtLine(reader.line_number()),
                      "more frame lines than 'Frames: " + std::to_string(declared_frames) +
                          "' (line " + std::to_string(frames_line) + ")");
    }
    frame_lines.emplace_back(line, reader.line_number());
  }
  if (static_cast<std::int64_t>(frame_lines.size()) != declared_frames) {
    ThrowInputError(file, AtLine(frames_line),
                    "'Frames: " + std::to_string(declared_frames) + "' but the file holds " +
                        std::to_string(frame_lines.size()) + " frame lines (truncated?)");
  }
  const int num_frames = static_cast<int>(declared_frames);

  // Marker names.
  std::vector<std::string> names;
  int num_end_sites = 0;
  for (const Node& n : nodes) {
    names.push_back(n.name);
    num_end_sites += n.end_site;
  }
  const std::string rename_note = text::MakeNamesUnique(&names);
  const int num_markers = static_cast<int>(names.size());
  text::CheckMarkerBudget(num_frames, num_markers, file);

  // Units.
  std::vector<Eigen::Matrix3d> rotations;
  std::vector<Eigen::Vector3d> positions;
  ForwardKinematics(nodes, nullptr, &rotations, &positions);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Eigen::Vector3d& p : positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double rest_size = (hi - lo).maxCoeff();
  std::string unit_name;
  double scale = options.scale_m;
  const bool guessed = !(scale > 0);
  if (guessed) scale = GuessBvhScale(rest_size, &unit_name);

  MarkerTrajectories markers(names, num_frames, rate_hz);
  std::vector<double> values(static_cast<std::size_t>(num_channels));
  for (int f = 0; f < num_frames; ++f) {
    const auto& [frame_text, n] = frame_lines[static_cast<std::size_t>(f)];
    const std::vector<std::string_view> words = text::SplitWhitespace(frame_text);
    if (static_cast<int>(words.size()) != num_channels) {
      ThrowInputError(file, AtLine(n),
                      "frame " + std::to_string(f + 1) + ": expected " +
                          std::to_string(num_channels) + " numbers (one per channel), found " +
                          std::to_string(words.size()));
    }
    for (int c = 0; c < num_channels; ++c) {
      if (!text::ParseDouble(words[static_cast<std::size_t>(c)], &values[c])) {
        ThrowInputError(file, AtLine(n),
                        "frame " + std::to_string(f + 1) + ", number " + std::to_string(c + 1) +
                            ": expected a finite number, found " +
                            text::Quote(words[static_cast<std::size_t>(c)]));
      }
    }
    ForwardKinematics(nodes, values.data(), &rotations, &positions);
    for (int m = 0; m < num_markers; ++m) {
      const Eigen::Vector3d p = positions[static_cast<std::size_t>(m)] * scale;
      if (!p.allFinite()) {
        ThrowInputError(file, AtLine(n),
                        "frame " + std::to_string(f + 1) + ": position of " +
                            text::Quote(names[static_cast<std::size_t>(m)]) +
                            " is not finite (values too large)");
      }
      markers.Set(f, m, p);
    }
  }

  const int num_joints = static_cast<int>(nodes.size()) - num_end_sites;
  markers.description =
      "BVH '" + file + "': " + std::to_string(num_joints) + " joints + " +
      std::to_string(num_end_sites) + " End Sites = " + std::to_string(num_markers) + " markers, " +
      std::to_string(num_channels) + " channels, " + std::to_string(num_frames) +
      " frames, Frame Time " + text::FormatDouble(frame_time) + " s (" +
      text::FormatShort(rate_hz) + " Hz); axes as in the file (BVH is normally y-up); ";
  if (guessed) {
    markers.description += "units guessed: 1 unit = " + text::FormatShort(scale) + " m (" +
                           unit_name + "; rest-pose size " + text::FormatShort(rest_size) +
                           " units = " + text::FormatShort(rest_size * scale) +
                           " m; give a skeleton scale to override)";
  } else {
    markers.description += "1 unit = " + text::FormatDouble(scale) + " m as given";
  }
  if (!rename_note.empty()) markers.description += "; " + rename_note;
  if (info) {
    info->num_joints = num_joints;
    info->num_end_sites = num_end_sites;
    info->num_channels = num_channels;
    info->max_depth = parser.max_depth();
    info->frame_time_s = frame_time;
    info->scale_m = scale;
    info->scale_guessed = guessed;
    info->rest_size_units = rest_size;
  }
  return markers;
}

MarkerTrajectories ReadBvh(const std::string& path, const BvhReadOptions& options, BvhInfo* info) {
  return ParseBvh(text::ReadTextFile(path), path, options, info);
}

}  // namespace meshsteer
