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
// --refine-rig (tag markers): the take's own observations refine the rig's camera orientations
// and time offsets, with --refine-positions the positions too (vision/reconstruct/
// sequence_adjustment.h); the markers are triangulated with the refined rig, which is written.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <sstream>
#include <thread>

#include <Eigen/Geometry>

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
#include "vision/reconstruct/sequence_adjustment.h"
#include "vision/overlay/overlay.h"
#include "vision/reconstruct/tracking_spec.h"
#include "vision/reconstruct/triangulate.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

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

// Per marker over the take, for the report: frames seen by 2+ cameras, tracked, views used and
// the reprojection RMS summed.
struct TrackCounts {
  explicit TrackCounts(int num_markers)
      : seen2(num_markers, 0), tracked(num_markers, 0), views_used(num_markers, 0),
        rms_sum(num_markers, 0.0) {}
  // sign -1 takes back a frame that is replaced.
  void Add(const reconstruct::FrameTriangulation& ft, int sign) {
    for (std::size_t m = 0; m < seen2.size(); ++m) {
      const reconstruct::TriangulationResult& r = ft.points[m];
      if (r.status == reconstruct::TriangulationStatus::kTooFewViews) continue;
      seen2[m] += sign;
      if (r.ok()) {
        tracked[m] += sign;
        rms_sum[m] += sign * r.rms_reprojection_px;
        views_used[m] += sign * r.num_views_used;
      }
    }
  }
  std::vector<int> seen2, tracked, views_used;
  std::vector<double> rms_sum;
};

// --refine-rig: the sequence adjustment of the take; when usable, writes the refined rig and
// triangulates every frame with it (frames and counts are replaced). Returns the report's lines.
std::string RefineRig(const CameraRig& rig,
                      const std::vector<std::vector<FrameObservations>>& observations,
                      int num_markers, const TrackCommandOptions& options,
                      const reconstruct::TriangulationOptions& tri,
                      std::vector<MarkerFrame>* frames, TrackCounts* counts) {
  std::ostringstream out;
  reconstruct::SequenceAdjustmentOptions o;
  o.num_threads = options.threads;
  o.refine_positions = options.refine_positions;
  auto not_refined = [&](const std::string& why) {
    return "warning: --refine-rig: the rig was not refined (" + why +
           "); the markers were triangulated with " + options.rig + "\n";
  };
  reconstruct::SequenceAdjustmentResult r;
  try {
    r = reconstruct::AdjustSequence(rig, observations, num_markers, o);
  } catch (const InputError& e) {
    return not_refined(e.what());
  }
  if (!r.usable) return not_refined(r.message);
  WriteRig(options.refine_rig, r.rig);
  char line[200];
  std::snprintf(line, sizeof(line),
                "refined the rig from %d points in %d frames: reprojection RMS %.3f -> %.3f px "
                "(%d of %d views kept), %.1f s\n",
                r.num_points_final, r.num_frames, r.initial_rms_px, r.final_rms_px,
                r.num_observations_final, r.num_observations, r.solve_time_s);
  out << line << "camera   moved_mm  turned_deg  time_offset_ms\n";
  for (int c = 0; c < rig.num_cameras(); ++c) {
    const CameraPoseDifference d = PoseDifference(rig.cameras[c].cam_from_world, r.rig.cameras[c].cam_from_world);
    std::snprintf(line, sizeof(line), "%-8s %8.1f  %10.3f  %14.2f\n", rig.cameras[c].name.c_str(),
                  1000.0 * d.centre_m, d.angle_rad * 180.0 / M_PI, 1000.0 * r.time_offsets_s[c]);
    out << line;
  }
  out << "wrote " << options.refine_rig << " ("
      << (options.refine_positions
              ? "camera " + rig.cameras[0].name + " and the distance from it to " +
                    rig.cameras[1].name + " are the given rig's"
              : "orientations refined, positions the given rig's (--refine-positions: them too)")
      << "; the time offsets are reported, not applied to the triangulation)\n";
  *counts = TrackCounts(num_markers);
  for (std::size_t f = 0; f < frames->size(); ++f) {
    reconstruct::FrameTriangulation ft =
        reconstruct::TriangulateFrame(r.rig, observations[f], num_markers, tri);
    counts->Add(ft, +1);
    (*frames)[f] = std::move(ft.markers);
  }
  return out.str();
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
  if (options.refine_positions && options.refine_rig.empty())
    ThrowInputError("", "--refine-positions", "needs --refine-rig RIG.yaml");
  if (!options.refine_rig.empty()) {
    if (fs::path(options.refine_rig).extension() != ".yaml" &&
        fs::path(options.refine_rig).extension() != ".yml")
      ThrowInputError(options.refine_rig, "--refine-rig", "expected a rig file name ending in .yaml");
    if (fs::absolute(options.refine_rig) == fs::absolute(options.rig))
      ThrowInputError(options.refine_rig, "--refine-rig",
                      "is the input rig; give another file for the refined rig");
    RefuseToOverwrite(options.refine_rig, options.force);
  }
  reconstruct::TriangulationOptions tri;
  tri.max_reprojection_error_px = options.max_reprojection_error_px;
  if (const std::string why = tri.Check(); !why.empty())
    ThrowInputError("", "--max-reprojection-error", why);

  const CameraRig rig = ReadRig(options.rig);
  const reconstruct::TrackingSpec spec = reconstruct::ReadTrackingSpec(options.markers);
  CheckCamerasMatchRig(rig, options.rig, options.cameras);
  const int num_cameras = static_cast<int>(options.cameras.size());

  if (!options.refine_rig.empty() && spec.spheres())
    ThrowInputError(options.markers, "--refine-rig",
                    "needs tag markers: colour markers get their identities in the tracker, "
                    "after the 2D observations the adjustment would need");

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
  // Only each frame's 3D markers are kept for the end (gap filling and smoothing need the whole
  // take): under 1 kB a frame for 16 markers, under 18 MB for 10 minutes at 30 Hz.
  std::vector<MarkerFrame> frames;
  // Every frame's 2D marker observations (about 1.5 kB a frame for 16 markers in 3 cameras):
  // with --refine-rig all of them (the sequence adjustment and the triangulation with the
  // refined rig); for colour markers only the head of the take that the backward pass reads,
  // with the full results there (ColourMarkerTracker::BackwardPassFrames).
  std::vector<std::vector<FrameObservations>> observations;
  std::vector<reconstruct::FrameTriangulation> head;
  // A colour take not labelled within its first max_unlabelled_frames frames keeps no head
  // (memory bounded by design): the frames before a later labelling are not tracked backwards.
  const std::int64_t max_unlabelled = options.max_unlabelled_frames;
  bool head_dropped = false;
  const reconstruct::ColourMarkerTracker* colour_tracker = fe->colour_tracker();
  TrackCounts counts(num_markers);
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
      if (colour_tracker && !head_dropped && colour_tracker->BackwardPassFrames() < 0 &&
          f >= max_unlabelled) {
        head_dropped = true;
        observations = {};
        head = {};
      }
      const bool in_head = colour_tracker && !head_dropped &&
                           (colour_tracker->BackwardPassFrames() < 0 ||
                            f < colour_tracker->BackwardPassFrames());
      if (!options.refine_rig.empty() || in_head) observations.push_back(std::move(per_camera));
      if (overlay_writer) {
        std::vector<std::vector<std::string>> problems(threads);
        ForEachCamera(threads, num_cameras, [&](int c, int t) {
          WriteOverlay(c, streams[c], *fe, ft.markers, names, &*overlay_writer, &problems[t]);
        });
        for (const auto& p : problems)
          for (const std::string& why : p)
            if (overlay_problems.size() < 5) overlay_problems.push_back(why);
      }
      counts.Add(ft, +1);
      if (in_head) head.push_back(ft);
      frames.push_back(std::move(ft.markers));
      const double fraction =
          expected_frames > 0 ? std::min(1.0, static_cast<double>(f + 1) / expected_frames) : 0.0;
      bar.Update(fraction, "frame " + std::to_string(f + 1));
    }
  }

  // Colour markers: the frames before the labelled one are tracked backwards from it (offline
  // only; `live` is causal and loses them).
  int backward_frames = 0;
  if (colour_tracker && !head.empty()) {
    std::vector<reconstruct::FrameTriangulation> before =
        colour_tracker->TrackBackward(observations, head, 1.0 / rate_hz);
    backward_frames = static_cast<int>(before.size());
    for (std::size_t f = 0; f < before.size(); ++f) {
      counts.Add(head[f], -1);
      counts.Add(before[f], +1);
      frames[f] = std::move(before[f].markers);
    }
  }
  head.clear();
  std::string refine_report;
  if (!options.refine_rig.empty())
    refine_report = RefineRig(rig, observations, num_markers, options, tri, &frames, &counts);

  MarkerTrajectories trajectories(names, static_cast<int>(frames.size()), rate_hz);
  for (int f = 0; f < static_cast<int>(frames.size()); ++f)
    for (int m = 0; m < num_markers; ++m)
      if (frames[f].valid[m]) trajectories.Set(f, m, frames[f].positions_m.col(m));
  // Short gaps (both ends tracked, at most fill_gap_frames long) are interpolated linearly;
  // longer gaps stay missing.
  // --smooth: the robust zero-phase smoother within tracked segments (before gap filling).
  reconstruct::SmoothingResult smoothing;
  std::string smoothing_warning;
  if (options.smooth_hz > 0) {
    reconstruct::SmootherOptions o;
    o.cutoff_hz = options.smooth_hz;
    smoothing = reconstruct::SmoothTrajectories(trajectories, o);
    trajectories = smoothing.trajectories;
    smoothing_warning = reconstruct::SmoothingWarning(smoothing, o);
    if (!smoothing_warning.empty()) smoothing_warning += " (--smooth)";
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
  if (colour_tracker) {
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
      if (head_dropped)
        out << "; labelled after the first " << max_unlabelled
            << " frames (--max-unlabelled-frames), which were not kept, so nothing before it is "
               "tracked backwards";
      if (st.relabelled > 0)
        out << "; identities lost and labelled afresh " << st.relabelled
            << (st.relabelled == 1 ? " time" : " times");
      if (st.exchanged > 0)
        out << "; " << st.exchanged << " swapped identities of same-coloured markers put right";
      out << "\n";
    }
  }
  out << (spec.spheres() ? "marker   colour  2+cams  tracked  recall  views  reproj_rms_px\n"
                         : "marker      tag  2+cams  tracked  recall  views  reproj_rms_px\n");
  int total_seen = 0, total_tracked = 0;
  double total_rms = 0.0;
  for (int m = 0; m < num_markers; ++m) {
    char line[160];
    const double recall = counts.seen2[m] ? 100.0 * counts.tracked[m] / counts.seen2[m] : 0.0;
    const std::string id =
        spec.spheres() ? spec.markers[m].colour : std::to_string(spec.markers[m].tag_id);
    std::snprintf(line, sizeof(line), "%-10s %6s  %6d  %7d  %5.1f%%  %5.2f  %13.3f\n",
                  spec.markers[m].name.c_str(), id.c_str(), counts.seen2[m], counts.tracked[m],
                  recall, counts.tracked[m] ? static_cast<double>(counts.views_used[m]) / counts.tracked[m] : 0.0,
                  counts.tracked[m] ? counts.rms_sum[m] / counts.tracked[m] : 0.0);
    out << line;
    total_seen += counts.seen2[m];
    total_tracked += counts.tracked[m];
    total_rms += counts.rms_sum[m];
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
  if (!smoothing_warning.empty()) out << "warning: " << smoothing_warning << "\n";
  if (long_gaps > 0)
    out << "left missing: " << long_gaps << " gaps longer than " << options.fill_gap_frames
        << " frames between tracked values (longest: " << spec.markers[longest.marker].name
        << ", frames " << longest.first + 1 << "-" << longest.first + longest.length << ", "
        << longest.length << " frames)\n";
  out << refine_report;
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
