// meshsteer detect: 2D marker detections (AprilTags or colour markers) in images, videos and
// image folders, written as CSV with a header row:
//   tags:    source,frame,id,quality,x0,y0,x1,y1,x2,y2,x3,y3   (quality = decision margin;
//            corners in libapriltag's order, OpenCV pixel convention)
//   colours: source,frame,id,quality,x,y                        (quality = roundness)
// frame is 0-based within each source. A truncated video is processed up to where it breaks,
// and the message says where.
#include <iomanip>
#include <sstream>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "apps/progress_bar.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "vision/capture/frame_source.h"
#include "vision/detect/apriltag_detector.h"
#include "vision/detect/colour_marker_detector.h"

namespace meshsteer {
namespace {

// "name:hue[:tolerance]", hue and tolerance in degrees.
detect::ColourRange ParseColour(const std::string& text, int id) {
  detect::ColourRange c;
  c.id = id;
  std::vector<std::string> parts;
  std::stringstream s(text);
  for (std::string p; std::getline(s, p, ':');) parts.push_back(p);
  auto fail = [&] {
    ThrowInputError("", "--colour", "expected NAME:HUE[:TOLERANCE] in degrees, e.g. red:0:15, found '" + text + "'");
  };
  if (parts.size() < 2 || parts.size() > 3 || parts[0].empty()) fail();
  c.name = parts[0];
  try {
    size_t used = 0;
    c.hue_deg = std::stod(parts[1], &used);
    if (used != parts[1].size()) fail();
    if (parts.size() == 3) {
      c.hue_tolerance_deg = std::stod(parts[2], &used);
      if (used != parts[2].size()) fail();
    }
  } catch (const std::logic_error&) {
    fail();
  }
  const std::string why = c.Check();
  if (!why.empty()) ThrowInputError("", "--colour " + text, why);
  return c;
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

int RunDetect(const DetectCommandOptions& options, std::ostream& out) {
  if (options.inputs.empty()) ThrowInputError("", "", "detect needs at least one image, video or folder");
  if (options.output.empty()) ThrowInputError("", "", "detect needs -o DETECTIONS.csv");
  RefuseToOverwrite(options.output, options.force);
  const bool colours = !options.colours.empty();
  std::unique_ptr<detect::AprilTagDetector> tags;
  std::unique_ptr<detect::ColourMarkerDetector> blobs;
  if (colours) {
    detect::ColourMarkerDetectorOptions o;
    for (size_t i = 0; i < options.colours.size(); ++i)
      o.colours.push_back(ParseColour(options.colours[i], static_cast<int>(i)));
    blobs = detect::ColourMarkerDetector::Create(o);
  } else {
    detect::AprilTagDetectorOptions o;
    o.family = detect::ParseTagFamily(options.family);
    o.quad_decimate = options.decimate;
    o.max_hamming = options.max_hamming;
    tags = detect::AprilTagDetector::Create(o);
  }
  // Open every source first: a missing file fails before any work.
  std::vector<std::unique_ptr<capture::FrameSource>> sources;
  std::int64_t total = 0;
  for (const std::string& input : options.inputs) {
    sources.push_back(capture::OpenFrameSource(input));
    total += std::max<std::int64_t>(sources.back()->frame_count(), 1);
  }
  AtomicOutputFile file(options.output);
  std::ostream& csv = file.stream();
  csv << std::setprecision(10);
  csv << (colours ? "source,frame,id,quality,x,y\n" : "source,frame,id,quality,x0,y0,x1,y1,x2,y2,x3,y3\n");
  std::int64_t frames = 0, detections = 0;
  std::vector<std::string> warnings;
  {
    ProgressBar bar("detect");
    for (auto& source : sources) {
      capture::Frame frame;
      std::int64_t seen = 0, found = 0;
      while (source->Next(&frame)) {
        const std::string name = CsvField(frame.path);
        if (colours) {
          const detect::ColourMarkerResult r = blobs->Detect(frame.view());
          for (const auto& m : r.markers) {
            csv << name << ',' << frame.index << ',' << options.colours[m.colour_id].substr(0, options.colours[m.colour_id].find(':'))
                << ',' << m.roundness << ',' << m.centre_px.x() << ',' << m.centre_px.y() << '\n';
          }
          found += static_cast<std::int64_t>(r.markers.size());
        } else {
          const detect::TagDetectionResult r = tags->Detect(frame.view());
          for (const auto& t : r.tags) {
            csv << name << ',' << frame.index << ',' << t.id << ',' << t.decision_margin;
            for (const auto& c : t.corners_px) csv << ',' << c.x() << ',' << c.y();
            csv << '\n';
          }
          found += static_cast<std::int64_t>(r.tags.size());
        }
        ++seen;
        ++frames;
        bar.Update(std::min(1.0, static_cast<double>(frames) / static_cast<double>(total)), source->name());
      }
      if (!source->end_message().empty()) warnings.push_back(source->end_message());
      if (found == 0)
        warnings.push_back(source->name() + ": no markers found in " + std::to_string(seen) +
                           " frames (wrong " + (colours ? "colour ranges" : "tag family '" + options.family + "'") +
                           ", markers too small or out of view?)");
      out << source->name() << ": " << seen << " frames, " << found << (colours ? " colour markers" : " tags") << "\n";
      detections += found;
    }
  }
  file.Commit();
  for (const std::string& w : warnings) out << "warning: " << w << "\n";
  out << "wrote " << options.output << ": " << detections << " detections in " << frames << " frames\n";
  return 0;
}

}  // namespace meshsteer
