// meshsteer track: AprilTag or colour markers in synchronised videos -> 3D marker trajectories.
//
//   meshsteer track --rig rig.yaml --markers markers.yaml --camera cam0.avi --camera cam1.avi
//                   --camera cam2.avi -o take.c3d [--reference MESH|MODEL]
//
// The videos are given in the rig's camera order and matched frame by frame by index. Per frame
// and camera: AprilTag detection at full resolution with edge refinement in undistorted
// coordinates, the marker pixel = the image of the tag's centre (vision/reconstruct/tag_centre.h);
// per marker: triangulation from every camera that saw it (vision/reconstruct/triangulate.h). A
// marker seen by fewer than 2 cameras is missing in that frame. A truncated video is processed up
// to where it breaks; the message says where.
// Colour markers (spec kind sphere): blobs of the spec's colours (vision/detect), identities
// across cameras and over time by vision/reconstruct/colour_tracker.h; markers sharing a colour
// are told apart at the start by the reference layout (--reference: a mesh whose vertices the
// spec names, or a trained model).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <thread>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "apps/progress_bar.h"
#include "calib/rig_io.h"
#include "core/error.h"
#include "core/formats/marker_io.h"
#include "vision/capture/frame_source.h"
#include "transfer/mesh_io.h"
#include "transfer/model.h"
#include "vision/frontend/marker_frontend.h"
#include "vision/reconstruct/marker_filter.h"
#include "vision/overlay/overlay.h"
#include "vision/reconstruct/tracking_spec.h"
#include "vision/reconstruct/triangulate.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

std::string RigNames(const CameraRig& rig) {
  std::string s;
  for (const RigCamera& c : rig.cameras) s += (s.empty() ? "" : " ") + c.name;
  return s;
}

// Per camera: its source and its current frame (detection and its counts are the front end's).
struct CameraStream {
  std::unique_ptr<capture::FrameSource> source;
  bool alive = true;
  capture::Frame frame;
  bool has_frame = false;
};

// Reads and detects the next frame of camera c (or tells the front end it has none).
void ProcessCamera(int c, CameraStream* s, frontend::MarkerFrontEnd* fe) {
  s->has_frame = s->alive && s->source->Next(&s->frame);
  if (!s->has_frame) {
    s->alive = false;
    fe->Skip(c);
    return;
  }
  fe->Detect(c, s->frame.view(), s->frame.index, s->frame.timestamp_s);
}

// fn(camera, thread) for every camera, the cameras split over `threads` threads (the calling
// one included); the first exception of any thread is rethrown after all have finished.
void ForEachCamera(int threads, int num_cameras, const std::function<void(int, int)>& fn) {
  std::vector<std::exception_ptr> errors(threads);
  auto work = [&](int t) {
    try {
      for (int c = t; c < num_cameras; c += threads) fn(c, t);
    } catch (...) {
      errors[t] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& th : pool) th.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

// --overlay: this frame of camera c with its detections and the reprojected 3D markers.
void WriteOverlay(int c, const CameraStream& s, const frontend::MarkerFrontEnd& fe,
                  const MarkerFrame& markers, const std::vector<std::string>& names,
                  overlay::OverlayWriter* writer, std::vector<std::string>* problems) {
  if (!s.has_frame) return;
  const RigCamera& camera = fe.rig().cameras[c];
  const frontend::CameraFrameResult& r = fe.last(c);
  std::vector<overlay::TagOutline> tags;
  for (std::size_t k = 0; k < r.tag_corners.size(); ++k)
    tags.push_back(overlay::TagOutline{r.observations.observations[k].marker, r.tag_corners[k]});
  const overlay::OverlayImage image = overlay::DrawOverlay(
      overlay::OverlayOptions(), s.frame.view(), camera, r.observations, markers, names,
      overlay::OverlayHeader(camera.name, s.frame.index, s.frame.timestamp_s), tags);
  const std::string why = writer->Write(camera.name, image.view());
  if (!why.empty()) problems->push_back(why);
}

}  // namespace

int RunTrack(const TrackCommandOptions& options, std::ostream& out) {
  if (options.rig.empty()) ThrowInputError("", "", "track needs --rig RIG.yaml");
  if (options.markers.empty()) ThrowInputError("", "", "track needs --markers SPEC.yaml");
  if (options.cameras.size() < 2)
    ThrowInputError("", "--camera",
                    "track needs at least 2 videos (--camera A.avi --camera B.avi "
                    "...), found " +
                        std::to_string(options.cameras.size()));
  if (options.output.empty()) ThrowInputError("", "", "track needs -o OUT.c3d|.trc|.csv");
  const std::optional<MarkerFormat> format = MarkerFormatFromPath(options.output);
  if (!format || !CanWriteMarkerFormat(*format))
    ThrowInputError(options.output, "", "expected an output ending in .c3d, .trc or .csv");
  if (options.threads < 1) ThrowInputError("", "--threads", "must be >= 1");
  if (options.max_frames < 0) ThrowInputError("", "--max-frames", "must be >= 0 (0 = all)");
  RefuseToOverwrite(options.output, options.force);
  reconstruct::TriangulationOptions tri;
  tri.max_reprojection_error_px = options.max_reprojection_error_px;
  if (const std::string why = tri.Check(); !why.empty())
    ThrowInputError("", "--max-reprojection-error", why);

  const CameraRig rig = ReadRig(options.rig);
  const reconstruct::TrackingSpec spec = reconstruct::ReadTrackingSpec(options.markers);
  const int num_cameras = static_cast<int>(options.cameras.size());
  if (rig.num_cameras() != num_cameras)
    ThrowInputError(options.rig, "",
                    "the rig has " + std::to_string(rig.num_cameras()) + " cameras (" +
                        RigNames(rig) + ") but " + std::to_string(num_cameras) +
                        " videos were given with --camera; give one video per rig camera, in "
                        "the rig's order");
  for (int c = 0; c < num_cameras; ++c) {
    const std::string stem = fs::path(options.cameras[c]).stem().string();
    const std::optional<CameraId> named = rig.FindCamera(stem);
    if (named && named->value != c)
      ThrowInputError(options.cameras[c], "",
                      "this video is --camera number " + std::to_string(c + 1) +
                          ", where the rig has camera '" + rig.cameras[c].name +
                          "', but its name is that of the rig's camera number " +
                          std::to_string(named->value + 1) +
                          "; give the videos in the rig's order (" + RigNames(rig) + ")");
  }

  frontend::FrontEndOptions fe_options;
  fe_options.family = options.family;
  fe_options.decimate = options.decimate;
  fe_options.max_hamming = options.max_hamming;
  fe_options.triangulation = tri;
  std::optional<frontend::MarkerFrontEnd> fe;
  try {
    fe.emplace(rig, spec,
               spec.spheres() ? ReferenceLayout(options.reference, spec, options.markers)
                              : Eigen::Matrix3Xd(),
               fe_options);
  } catch (const InputError& e) {
    if (!spec.spheres() || !options.reference.empty()) throw;
    ThrowInputError(options.markers, "",
                    std::string(e.what()) + "; give --reference MESH (the mesh the spec's "
                                            "vertices belong to) or --reference MODEL.msm");
  }
  std::vector<CameraStream> streams(num_cameras);
  std::int64_t expected_frames = 0;
  for (int c = 0; c < num_cameras; ++c) {
    CameraStream& s = streams[c];
    s.source = capture::OpenFrameSource(options.cameras[c]);
    if (const std::string why = frontend::SizeMismatch(rig, c, s.source->width(),
                                                       s.source->height(), options.rig);
        !why.empty())
      ThrowInputError(options.cameras[c], "", why);
    expected_frames = std::max(expected_frames, s.source->frame_count());
  }
  if (options.max_frames > 0)
    expected_frames = expected_frames > 0
                          ? std::min<std::int64_t>(expected_frames, options.max_frames)
                          : options.max_frames;
  const double rate_hz = streams[0].source->rate_hz() > 0 ? streams[0].source->rate_hz() : 30.0;

  const int num_markers = static_cast<int>(spec.markers.size());
  std::vector<std::string> names;
  for (const reconstruct::TrackedMarker& m : spec.markers) names.push_back(m.name);
  std::optional<overlay::OverlayWriter> overlay_writer;
  std::vector<std::string> overlay_problems;
  if (!options.overlay_dir.empty()) {
    overlay::OverlayWriterOptions o;
    o.rate_hz = rate_hz;
    overlay_writer.emplace(options.overlay_dir, o);
  }
  std::vector<reconstruct::FrameTriangulation> frames;
  std::vector<std::vector<FrameObservations>> observations;  // colour specs: per frame, for the backward pass
  std::vector<int> seen2(num_markers, 0), tracked(num_markers, 0), views_used(num_markers, 0);
  std::vector<double> rms_sum(num_markers, 0.0);
  {
    ProgressBar bar("track");
    const int threads = std::min(options.threads, num_cameras);
    for (std::int64_t f = 0; options.max_frames == 0 || f < options.max_frames; ++f) {
      // Cameras are split over the threads; each stream is touched by one thread only.
      ForEachCamera(threads, num_cameras, [&](int c, int) { ProcessCamera(c, &streams[c], &*fe); });
      if (std::none_of(streams.begin(), streams.end(),
                       [](const CameraStream& s) { return s.alive; }))
        break;  // every source has ended
      std::vector<FrameObservations> per_camera;
      for (int c = 0; c < num_cameras; ++c)
        if (fe->last(c).has_frame) per_camera.push_back(fe->last(c).observations);
      reconstruct::FrameTriangulation ft = fe->Reconstruct(per_camera, 1.0 / rate_hz);
      if (fe->colour_tracker()) observations.push_back(std::move(per_camera));
      if (overlay_writer) {
        std::vector<std::vector<std::string>> problems(threads);
        ForEachCamera(threads, num_cameras, [&](int c, int t) {
          WriteOverlay(c, streams[c], *fe, ft.markers, names, &*overlay_writer, &problems[t]);
        });
        for (const auto& p : problems)
          for (const std::string& why : p)
            if (overlay_problems.size() < 5) overlay_problems.push_back(why);
      }
      frames.push_back(std::move(ft));
      const double fraction =
          expected_frames > 0 ? std::min(1.0, static_cast<double>(f + 1) / expected_frames) : 0.0;
      bar.Update(fraction, "frame " + std::to_string(f + 1));
    }
  }

  // Colour markers: the frames before the labelled one are tracked backwards from it (offline
  // only; `live` is causal and loses them).
  int backward_frames = 0;
  if (const reconstruct::ColourMarkerTracker* colour_tracker = fe->colour_tracker()) {
    std::vector<reconstruct::FrameTriangulation> before =
        colour_tracker->TrackBackward(observations, frames, 1.0 / rate_hz);
    backward_frames = static_cast<int>(before.size());
    for (std::size_t f = 0; f < before.size(); ++f) frames[f] = std::move(before[f]);
  }
  for (const reconstruct::FrameTriangulation& ft : frames)
    for (int m = 0; m < num_markers; ++m) {
      const reconstruct::TriangulationResult& r = ft.points[m];
      if (r.status == reconstruct::TriangulationStatus::kTooFewViews) continue;
      ++seen2[m];
      if (r.ok()) {
        ++tracked[m];
        rms_sum[m] += r.rms_reprojection_px;
        views_used[m] += r.num_views_used;
      }
    }

  MarkerTrajectories trajectories(names, static_cast<int>(frames.size()), rate_hz);
  for (int f = 0; f < static_cast<int>(frames.size()); ++f)
    for (int m = 0; m < num_markers; ++m)
      if (frames[f].markers.valid[m]) trajectories.Set(f, m, frames[f].markers.positions_m.col(m));
  // Short gaps (both ends tracked, at most fill_gap_frames long) are interpolated linearly;
  // longer gaps stay missing.
  // --smooth: the robust zero-phase smoother within tracked segments (before gap filling).
  reconstruct::SmoothingResult smoothing;
  if (options.smooth_hz > 0) {
    reconstruct::SmootherOptions o;
    o.cutoff_hz = options.smooth_hz;
    smoothing = reconstruct::SmoothTrajectories(trajectories, o);
    trajectories = smoothing.trajectories;
  }
  // Longer gaps (and missing values before the first or after the last tracked one) are left
  // missing and reported.
  long filled = 0;
  int filled_gaps = 0, long_gaps = 0;
  struct Gap {
    int marker = -1, first = 0, length = 0;
  } longest;
  {
    for (int m = 0; m < num_markers; ++m) {
      int last = -1;
      for (int f = 0; f < trajectories.num_frames(); ++f) {
        if (!trajectories.valid(f, m)) continue;
        const int gap = f - last - 1;
        if (last >= 0 && gap > options.fill_gap_frames) {
          ++long_gaps;
          if (gap > longest.length) longest = Gap{m, last + 1, gap};
        }
        if (last >= 0 && gap > 0 && gap <= options.fill_gap_frames) {
          const Eigen::Vector3d a = trajectories.position(last, m), b = trajectories.position(f, m);
          for (int g = last + 1; g < f; ++g) {
            const double w = static_cast<double>(g - last) / (f - last);
            trajectories.Set(g, m, (1 - w) * a + w * b);
          }
          filled += gap;
          ++filled_gaps;
        }
        last = f;
      }
    }
  }
  trajectories.description =
      "meshsteer track: " + std::to_string(num_cameras) + " cameras, rig " + options.rig;
  WriteMarkers(options.output, trajectories, format);

  // Report.
  std::vector<std::string> warnings;
  for (int c = 0; c < num_cameras; ++c) {
    const CameraStream& s = streams[c];
    const frontend::CameraCounts& n = fe->counts(c);
    out << rig.cameras[c].name << " (" << s.source->name() << "): " << n.frames << " frames, "
        << n.detections << (spec.spheres() ? " blobs of the spec's colours" : " marker detections");
    if (n.foreign_tags > 0) out << ", " << n.foreign_tags << " tags not in the spec";
    out << "\n";
    if (!s.source->end_message().empty()) warnings.push_back(s.source->end_message());
    if (n.frames > 0 && n.detections == 0)
      warnings.push_back(rig.cameras[c].name + " (" + s.source->name() +
                         ") saw no marker of the spec in " + std::to_string(n.frames) + " frames");
  }
  if (const reconstruct::ColourMarkerTracker* colour_tracker = fe->colour_tracker()) {
    const reconstruct::ColourTrackerStats& st = colour_tracker->stats();
    out << "colour tracking: " << st.points << " points from " << st.candidates
        << " epipolar pairs, " << st.assigned << " given to markers, " << st.unassigned
        << " outside every gate; ";
    if (st.start_frame < 0) {
      warnings.push_back("the colour markers were never labelled: no frame showed enough of them "
                         "clearly (at least 75 % of the markers in 2+ cameras)");
      out << "never labelled\n";
    } else {
      out << "labelled at frame " << st.start_frame + 1;
      if (st.start_second_residual_m > 0)
        out << " (layout fit RMS " << st.start_residual_m << ", next best labelling "
            << st.start_second_residual_m << ")";
      if (backward_frames > 0)
        out << "; " << (backward_frames == 1 ? "frame 1" : "frames 1-" + std::to_string(backward_frames))
            << " also tracked backwards (offline)";
      out << "\n";
    }
  }
  out << (spec.spheres() ? "marker   colour  2+cams  tracked  recall  views  reproj_rms_px\n"
                         : "marker      tag  2+cams  tracked  recall  views  reproj_rms_px\n");
  int total_seen = 0, total_tracked = 0;
  double total_rms = 0.0;
  for (int m = 0; m < num_markers; ++m) {
    char line[160];
    const double recall = seen2[m] ? 100.0 * tracked[m] / seen2[m] : 0.0;
    const std::string id =
        spec.spheres() ? spec.markers[m].colour : std::to_string(spec.markers[m].tag_id);
    std::snprintf(line, sizeof(line), "%-10s %6s  %6d  %7d  %5.1f%%  %5.2f  %13.3f\n",
                  spec.markers[m].name.c_str(), id.c_str(), seen2[m], tracked[m],
                  recall, tracked[m] ? static_cast<double>(views_used[m]) / tracked[m] : 0.0,
                  tracked[m] ? rms_sum[m] / tracked[m] : 0.0);
    out << line;
    total_seen += seen2[m];
    total_tracked += tracked[m];
    total_rms += rms_sum[m];
  }
  char summary[200];
  std::snprintf(summary, sizeof(summary),
                "recall %.1f%% (%d of %d marker-frames seen by 2+ cameras), mean reprojection "
                "RMS %.3f px\n",
                total_seen ? 100.0 * total_tracked / total_seen : 0.0, total_tracked, total_seen,
                total_tracked ? total_rms / total_tracked : 0.0);
  out << summary;
  for (const std::string& w : warnings) out << "warning: " << w << "\n";
  if (filled > 0)
    out << "filled " << filled << " values in " << filled_gaps << " gaps of at most "
        << options.fill_gap_frames << " frames by linear interpolation (--fill-gaps)\n";
  if (options.smooth_hz > 0)
    out << "smoothed " << smoothing.num_segments << " tracked segments (cutoff "
        << options.smooth_hz << " Hz, zero phase); " << smoothing.num_outliers
        << " values more than 2 cm off the smooth curve were replaced by it\n";
  if (long_gaps > 0)
    out << "left missing: " << long_gaps << " gaps longer than " << options.fill_gap_frames
        << " frames between tracked values (longest: " << spec.markers[longest.marker].name
        << ", frames " << longest.first + 1 << "-" << longest.first + longest.length << ", "
        << longest.length << " frames)\n";
  out << "wrote " << options.output << ": " << frames.size() << " frames, " << num_markers
      << " markers, " << trajectories.CountValid() << " values\n";
  if (overlay_writer) {
    const overlay::OverlayWriterSummary summary = overlay_writer->Close();
    out << summary.Message() << "\n";
    for (const std::string& why : overlay_problems) out << "warning: overlay: " << why << "\n";
  }
  return 0;
}

}  // namespace meshsteer
