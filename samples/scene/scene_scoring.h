// Scores tracked 3D markers against a scene folder's ground truth (scene_writer.h):
// markers.csv gives the true positions, truth2d/camK.csv which cameras see each marker. This is
// how the figures of docs/end-to-end.md and docs/detection.md are measured
// (`meshsteer eval-markers --scene DIR --pred OUT.csv`).
//
// Frame f of the prediction is frame f of markers.csv and of truth2d (a scene with synchronised
// cameras: no jitter, drops or start offsets). A marker-frame is "visible in 2+ cameras" when
// the centre (truth2d point 0) is visible in at least two cameras; for tag markers, "large"
// views also have all four corners visible and a shortest side of at least min_side_px.
// truth2d/NAME.csv is read for each camera of the scene's rig.yaml (cam0, cam1, ... without
// one); a scene written without truth2d (output.truth2d false) scores the errors only.
#ifndef MESHSTEER_SAMPLES_SCENE_SCENE_SCORING_H_
#define MESHSTEER_SAMPLES_SCENE_SCENE_SCORING_H_

#include <string>
#include <vector>

#include "core/marker_trajectories.h"

namespace meshsteer::scene {

struct MarkerScoreOptions {
  double min_side_px = 16.0;  // a tag view counts as large from this shortest side on
  double wrong_mm = 20.0;     // values farther than this from the truth count as wrong
};

// Counts over marker-frames; errors over the predicted values.
struct MarkerScoreRow {
  std::string name;
  int values = 0;            // predicted values compared
  int wrong = 0;             // of them farther than wrong_mm
  double rms_mm = 0.0, max_mm = 0.0;
  int visible_2plus = 0;     // marker-frames whose centre 2+ cameras see
  int tracked_visible_2plus = 0;
  int large_2plus = 0;       // marker-frames with large views in 2+ cameras (tags)
  int tracked_large_2plus = 0;
  int tracked_not_visible = 0;  // values where fewer than 2 cameras see the centre (0 without truth2d)
  int truth_values = 0;         // marker-frames in markers.csv, hidden ones included
};

struct MarkerScore {
  int num_frames = 0;
  int num_cameras = 0;  // cameras with 2D truth; 0: no truth2d/, the visibility counts are 0
  double median_mm = 0.0;
  // Not empty when the scene's frames are not markers.csv frames (scene.yaml: timestamp
  // jitter, start offsets or dropped frames): the scores are then approximate.
  std::string warning;
  std::vector<MarkerScoreRow> markers;  // in the prediction's order
  MarkerScoreRow total;                 // name "all"
};

// Throws InputError for a missing or malformed markers.csv / truth2d file (of fewer than two
// cameras), a predicted marker
// that the scene does not have, or more predicted frames than the scene holds.
MarkerScore ScoreTrackedMarkers(const std::string& scene_dir, const MarkerTrajectories& pred,
                                const MarkerScoreOptions& options = {});

// A table: one row per marker and the total, recall in percent.
std::string FormatMarkerScore(const MarkerScore& score, const MarkerScoreOptions& options = {});

}  // namespace meshsteer::scene

#endif  // MESHSTEER_SAMPLES_SCENE_SCENE_SCORING_H_
