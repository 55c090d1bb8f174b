// The meshsteer subcommands as plain functions with options structs (no CLI library here), so
// that main.cc only parses and tests can call them directly. Each returns the exit status and
// throws meshsteer::InputError on bad input.
#ifndef MESHSTEER_APPS_COMMANDS_H_
#define MESHSTEER_APPS_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "core/formats/marker_io.h"

namespace meshsteer {

// What kind of data a path holds, judged by its extension (a folder is a mesh sequence).
enum class FileKind { kMarkers, kMesh, kRig, kUnknown };
FileKind ClassifyPath(const std::string& path);

struct InfoOptions {
  std::vector<std::string> files;
  MarkerReadOptions markers;  // --rate, --names, --scale for formats that need them
  std::string base_mesh;      // topology for point caches (.pc2)
};
int RunInfo(const InfoOptions& options, std::ostream& out);

struct ConvertOptions {
  std::string input;
  std::string output;
  MarkerReadOptions markers;
  std::string base_mesh;
  std::string format;  // mesh output: obj | ply | glb | pc2 (default: from the output path)
  double mesh_rate_hz = 0;  // frame rate to store in mesh outputs when the input has none
  bool force = false;  // replace an existing output
};
int RunConvert(const ConvertOptions& options, std::ostream& out);

struct EvalOptions {
  std::string truth, pred;  // compare two sequences
  std::string rest;         // rest mesh giving d (default: truth's rest, else frame 1)
  bool per_frame = false;
  bool json = false;
  // Held-out evaluation on one sequence with virtual markers.
  bool heldout = false;
  std::string mesh;
  std::string protocol = "loo";
  std::string frames;              // "A-B", 1-based; empty = all
  int num_markers = 16;            // farthest-point sampled when marker_vertices is empty
  std::vector<int> marker_vertices;
  double noise_percent = 0.0;      // sigma per coordinate, % of the bounding-box diagonal
  unsigned seed = 1;
  std::string spec;                // optional marker spec: names, graph (its vertices are the markers)
  bool baselines_only = false;     // skip the part-based model
  std::string up = "y";            // the mesh's up axis (model training)
  // --truth/--pred with baselines: trained on this mesh sequence and its virtual markers at
  // the spec's vertices (--spec), driven by `markers` (the motion that made --pred).
  std::string baselines_from;
  std::string markers;
  MarkerReadOptions marker_read;
  std::string model;               // seam edges from this model's parts
};
int RunEval(const EvalOptions& options, std::ostream& out);

// eval-markers: tracked 3D markers against a synthetic scene's truth (samples/scene/scene_scoring.h).
struct EvalMarkersOptions {
  std::string scene;   // folder of meshsteer synth (markers.csv, truth2d/)
  std::string pred;    // tracked markers (C3D, TRC, CSV)
  MarkerReadOptions marker_read;
  double min_side_px = 16.0;
  double wrong_mm = 20.0;
  bool json = false;
};
int RunEvalMarkers(const EvalMarkersOptions& options, std::ostream& out);

// Transfer back end (issue 4): train, animate, markers-from-mesh.
struct TrainCommandOptions {
  std::string mesh;        // mesh sequence (any mesh format)
  std::string base_mesh;   // topology for .pc2 inputs
  std::string markers;     // training markers (C3D/TRC/CSV/BVH/...)
  MarkerReadOptions marker_read;
  std::string spec;        // marker spec YAML
  std::string output;      // model file
  std::string report_dir;  // optional: pictures (PNG) and report.txt
  bool synchronized = false;
  std::string up = "y";    // mesh up axis: x, y, z, -x, -y, -z
  std::string marker_axes;       // marker axes -> mesh axes, "A,B,C" (ParseMarkerAxes)
  double marker_scale = 1.0;     // marker units -> mesh units
  double marker_noise = 0.0;     // sigma per coordinate in mesh units; 0 = exact or estimated
  // Overrides of the measured defaults (<= 0 / negative = keep the default).
  int parts = 0;
  int overlap_rings = -1;
  int shape_modes = -1;
  double beta = -1.0;
  int iterations = -1;
  double marker_weight = -1.0;
  int marker_prior = -1;           // neighbours of the marker prior (0 = off)
  double marker_prior_floor = -1.0;
  bool force = false;      // replace an existing model file
};
int RunTrain(const TrainCommandOptions& options, std::ostream& out);

struct AnimateOptions {
  std::string model;
  std::string markers;
  MarkerReadOptions marker_read;
  std::string output;      // folder (obj/ply frames) or .glb / .pc2 file
  std::string format;      // obj | ply | glb | pc2 (default: from the output path)
  double marker_scale = 1.0;   // driving markers to mesh units (e.g. 1.22 / 1.28 for VHDC)
  std::string marker_axes;     // marker axes -> mesh axes, "A,B,C" (ParseMarkerAxes)
  std::string contact_sheet;   // optional PNG: a row of synthesised frames
  double marker_noise = -1.0;  // sigma (mesh units) for the marker weight; < 0 = as trained
  std::string reference_mesh;  // optional: a row of this sequence above (e.g. the training mesh)
  int sheet_frames = 8;
  bool auto_scale = false;     // scale so the reference edge matches the training mesh's
  std::string first_last;      // optional frame range A-B of the marker file (1-based)
  int use_marker_positions = -1;  // -1 as trained, 0 no, 1 yes
  bool force = false;
};
int RunAnimate(const AnimateOptions& options, std::ostream& out);

struct MarkersFromMeshOptions {
  std::string mesh;
  std::string base_mesh;
  std::string spec;            // marker spec; or num_markers for farthest-point markers
  int num_markers = 0;         // > 0 without spec: farthest-point sampled markers
  std::string write_spec;      // with num_markers: write the generated spec here
  std::string output;          // .c3d / .trc / .csv
  double noise_percent = 0.0;  // Gaussian sigma per coordinate, % of the bounding-box diagonal
  double noise_m = 0.0;        // the same in mesh units (alternative)
  double dropout = 0.0;        // probability that a marker value is missing
  double rate_hz = 0.0;        // frame rate when the mesh has none (default 30)
  unsigned seed = 1;
  bool force = false;
};
int RunMarkersFromMesh(const MarkersFromMeshOptions& options, std::ostream& out);

// Front end (issue 6): 2D detections of AprilTags or colour markers.
struct DetectCommandOptions {
  std::vector<std::string> inputs;   // images, videos, image folders
  std::string output;                // CSV
  std::string family = "tag36h11";
  std::vector<std::string> colours;  // NAME:HUE[:TOL]; non-empty = colour markers instead of tags
  double decimate = 1.0;             // libapriltag quad_decimate (1: small, distant tags decode)
  int max_hamming = 1;
  bool force = false;
};
int RunDetect(const DetectCommandOptions& options, std::ostream& out);

// --- track (issue 6): apps/track.cc ---
struct TrackCommandOptions {
  std::string rig;                   // rig YAML (calib/rig_io.h)
  std::string markers;               // markers.yaml with a `tracking:` list (tag ids or colours)
  std::string reference;             // colour markers sharing a colour: a mesh whose vertices the
                                     // spec names, or a model (.msm), gives their layout
  std::vector<std::string> cameras;  // one video (or image folder) per rig camera, in rig order
  std::string output;                // .c3d / .trc / .csv
  std::string family;                // tag family; empty = the spec's, else tag36h11
  double decimate = 1.0;             // libapriltag quad_decimate (1: the tags are small)
  int max_hamming = 1;
  double max_reprojection_error_px = 4.0;  // views beyond this are outliers
  int max_frames = 0;                // 0 = all
  int fill_gap_frames = 5;           // interpolate gaps up to this long (0 = none)
  double smooth_hz = 0.0;            // > 0: zero-phase smoothing with this cutoff (0 = none)
  int threads = 2;                   // detection threads (cameras are split over them)
  std::string overlay_dir;           // also write per-camera overlay videos here
  // Tag specs: refine the rig's extrinsics and time offsets from the take (sequence bundle
  // adjustment, vision/reconstruct/sequence_adjustment.h), write the refined rig here and
  // triangulate the markers with it. Empty = off.
  std::string refine_rig;
  bool refine_positions = false;     // with refine_rig: the camera positions too (not only the
                                     // orientations and time offsets)
  // Colour markers: the frames kept for the backward pass while the labelling has not happened
  // (memory bounded by design); labelled later, the frames before it stay as tracked.
  int max_unlabelled_frames = 900;
  bool force = false;
};
int RunTrack(const TrackCommandOptions& options, std::ostream& out);
// --- end track ---

// --- run (issue 7): apps/run.cc ---
struct RunCommandOptions {
  std::string board;                       // calibration board (with calib_cameras)
  std::vector<std::string> calib_cameras;  // board videos, one per camera, in the take's order
  std::string rig;                         // or an already calibrated rig
  std::string world_from;                  // express the new calibration in this rig's world
  bool share_intrinsics = false;           // identical cameras (calibration)
  std::vector<std::string> cameras;        // the take: one video per camera
  std::string markers;                     // tracking spec (markers.yaml)
  std::string model;                       // trained model (meshsteer train)
  std::string output_dir;
  std::string marker_axes;                 // tracked markers -> mesh axes (ParseMarkerAxes)
  double marker_scale = 1.0;
  int use_marker_positions = -1;           // -1 as trained
  std::string truth;                       // synthetic scene folder: score every stage
  int max_frames = 0;                      // 0 = all
  int sheet_frames = 8;
  int threads = 2;
  bool force = false;
};
int RunRun(const RunCommandOptions& options, std::ostream& out);
// --- end run ---

// --- live (issue 7): apps/live.cc, the view apps/live_view.h ---
struct LiveOptions {
  std::string rig;                   // calibrated rig (its world = the model's mesh space, unless
                                     // --marker-axes / --marker-scale say otherwise)
  std::string markers;               // tracking spec (markers.yaml)
  std::string model;                 // trained model (meshsteer train)
  std::string reference;             // colour markers sharing a colour: layout (default: the model)
  std::vector<std::string> cameras;  // /dev/videoN or video files / image folders, in rig order
  bool realtime = false;             // files: play at their frame rate (else as fast as possible)
  bool loop = false;                 // files: start again at the end (a demo that runs on)
  std::string marker_axes;           // tracked markers -> mesh axes (ParseMarkerAxes)
  double marker_scale = 1.0;
  int use_marker_positions = -1;     // -1 as trained
  std::string host = "127.0.0.1";
  int port = 8765;                   // 0: any free port
  bool no_view = false;              // no web view (figures only)
  std::string three_dir;             // three.js build folder (default: MESHSTEER_THREE_DIR)
  double seconds = 0.0;              // stop after this long (0: when the sources end)
  double linger_seconds = 0.0;       // keep serving the last mesh this long after the end
  int max_frames = 0;                // 0 = all
  bool tracking_mode = true;         // AprilTag tracking windows between full searches (the
  int full_search_interval = 3;      // budget of 3 cameras at 30 frames/s on 2 cores needs them)
  bool full_search_on_loss = false;  // also search whole frames when a tracked tag is lost
  bool stagger_full_searches = false;  // the cameras' full searches in turn
  bool background_full_searches = false;  // full searches on worker threads, frames never wait
  int full_search_slices = 0;        // a full search spread over this many frames, a band each
                                     // (0: 3 with blocking full searches in tracking mode)
  double exposure_ms = 0.0;          // V4L2 cameras: the exposure time to set (0: leave it)
  double decimate = 1.0;
  std::string markers_out;           // also write the tracked markers (.c3d/.trc/.csv)
  std::string stats_out;             // the figures as JSON
  bool force = false;
};
int RunLive(const LiveOptions& options, std::ostream& out);
// --- end live ---

// --- capture (issue 6): apps/cameras.cc, apps/record.cc ---
// V4L2 devices go through capture::CurrentV4l2Syscalls(), so tests install the emulated device.
struct CamerasOptions {
  std::vector<std::string> devices;  // empty: every /dev/video* node
  bool controls = true;              // also list the controls
};
// Lists devices, capabilities, formats with sizes and rates, and controls. Status 1 with a
// message when no device exists; a node that cannot be opened is reported on its line.
int RunCameras(const CamerasOptions& options, std::ostream& out);

struct RecordOptions {
  std::vector<std::string> cameras;  // /dev/videoN, one per camera (cam0, cam1, ... in the take)
  std::string output;                // the take folder
  std::string size;                  // "WxH"; empty: the driver's current size
  double rate_hz = 0;                // 0: the driver's current rate
  std::string format;                // mjpg | yuyv; empty: MJPG if offered, else YUYV
  std::int64_t frames = 0;           // stop after this many frames per camera (0: no limit)
  double seconds = 0;                // stop after this long (0: no limit); neither: until Ctrl-C
  bool lock_controls = true;         // auto exposure / focus / white balance off where present
  double exposure_ms = 0.0;          // with the locks: the exposure time to set (0: leave it)
  int buffers = 4;
  int timeout_ms = 2000;             // a camera silent this long has stalled (it stops)
  bool force = false;                // replace an existing take
  bool progress = true;
  void Check() const;                // InputError for bad values
};
// Records every camera on its own thread into TAKE/camK.avi (MJPEG passed through; YUYV as raw
// YUY2) and TAKE/camK.csv (one line a frame, flushed as it goes), then TAKE/take.txt. SIGINT and
// SIGTERM stop cleanly. Status 0 when every camera recorded to the end, 2 when one stopped early
// (unplugged, stalled, disk full): the message says which and at which frame.
int RunRecord(const RecordOptions& options, std::ostream& out);
// --- end capture ---

struct SynthOptions {
  bool list = false;
  std::string preset;
  std::string scene_file;  // YAML or JSON scene file (may start with `preset: NAME`)
  std::string output_dir;
  std::optional<std::uint64_t> seed;  // overrides the preset's / file's seed
  int frames = 0;                     // > 0 overrides the number of frames
  bool force = false;                 // replace a previous scene folder
};
int RunSynth(const SynthOptions& options, std::ostream& out);

struct DemoOptions {
  std::string output_dir = "demo_out";
  bool formats_only = false;  // only the file-format round trip (seconds)
  bool skip_videos = false;   // part 2 (videos -> mesh) off
  int video_frames = 90;      // frames of the rendered trot
  bool two_performers = false;  // instead: two performers steer the horse (paper's Figure 1)
};
int RunDemo(const DemoOptions& options, std::ostream& out);

// --- calibration (issue 5): apps/calibrate.cc, apps/board.cc ---
struct CalibrateOptions {
  std::string board;                 // board file or inline spec (calib/board.h)
  std::vector<std::string> cameras;  // one video file or image folder per camera, in rig order
  std::vector<std::string> names;    // camera names (default: the inputs' stems)
  std::string output;                // rig file (YAML, calib/rig_io.h)
  std::string report_dir;            // report.txt, report.md, coverage_<camera>.png
  std::string anipose;               // aniposelib TOML (metres)
  std::string intrinsics;            // known intrinsics: rig YAML or aniposelib TOML, by name
  bool fix_intrinsics = false;       // keep the known intrinsics fixed
  bool share_intrinsics = false;     // identical cameras: one set of intrinsics
  bool board_on_floor = false;       // world = the board in the frame most cameras saw, z up
  int max_frames = 600;              // frames searched per input (a longer video is strided)
  int threads = 2;
};
int RunCalibrate(const CalibrateOptions& options, std::ostream& out);

struct BoardCommandOptions {
  std::string board;  // board file or inline spec
  bool print = false;
  std::string output;  // .png or .pdf (with print)
  double dots_per_inch = 300;
  double margin_m = 0.01;
};
int RunBoard(const BoardCommandOptions& options, std::ostream& out);
// --- end calibration ---

}  // namespace meshsteer

#endif  // MESHSTEER_APPS_COMMANDS_H_
