// Helpers shared by several meshsteer commands (not part of the commands' interface).
#ifndef MESHSTEER_APPS_COMMAND_UTIL_H_
#define MESHSTEER_APPS_COMMAND_UTIL_H_

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "core/marker_trajectories.h"
#include "transfer/mesh_sequence.h"
#include "transfer/model.h"
#include "vision/reconstruct/tracking_spec.h"

namespace meshsteer {

struct CameraRig;
namespace capture {
class FrameSource;
}

// InputError "output exists (use --force to replace it)" unless `force` or `path` is absent.
void RefuseToOverwrite(const std::string& path, bool force);

// Writes a mesh sequence where the user asked: a .glb/.pc2 file, a one-frame .obj/.ply/.off
// file, or (any other name) a folder of frames in `format_name` (obj, ply, off; default obj).
// Returns the format's name. Throws InputError for an unknown format or a multi-frame
// sequence aimed at a single-frame file name.
std::string WriteMeshOutput(const std::string& path, const MeshSequence& sequence,
                            const std::string& format_name, bool force);

// "x", "y", "z", "-x", "-y", "-z" -> unit vector; InputError naming `option` otherwise.
Eigen::Vector3d ParseAxis(const std::string& text, const std::string& option);

// Marker axes to mesh axes: "A,B,C" says the mesh's x, y and z are the markers' A, B and C
// (each x, y, z, -x, -y or -z), e.g. "y,z,x" for z-up, x-forward markers and a y-up mesh
// facing +z. Empty = identity. InputError unless it is a rotation.
Eigen::Matrix3d ParseMarkerAxes(const std::string& text, const std::string& option);

// x <- scale * (rotation * x) for every valid marker value.
void TransformMarkers(const Eigen::Matrix3d& rotation, double scale, MarkerTrajectories* markers);

// The markers' layout for telling same-coloured markers apart (meshsteer track, live): the
// tracking spec's vertices in a mesh's first frame, or in a trained model's rest mesh (by
// name). Empty when `path` is empty. InputError naming the file for a marker it lacks.
Eigen::Matrix3Xd ReferenceLayout(const std::string& path, const reconstruct::TrackingSpec& spec,
                                 const std::string& spec_path);

// InputError unless every marker of the model is one the tracking spec tracks (a model trained
// with another marker spec is refused, naming the missing markers).
void CheckModelAgainstSpec(const Model& model, const std::string& model_path,
                           const reconstruct::TrackingSpec& spec, const std::string& spec_path);

// The rig's camera names, space-separated ("cam0 cam1 cam2").
std::string RigNames(const CameraRig& rig);

// InputError unless the --camera sources fit the rig (track, run, live): one per rig camera, and
// none named after another rig camera than its own (cam1.avi given as the rig's first camera).
void CheckCamerasMatchRig(const CameraRig& rig, const std::string& rig_path,
                          const std::vector<std::string>& cameras);

// InputError unless the take's video files (sources[c] opened from paths[c]) are of one take:
// one frame rate and one length. V4L2 devices, and rates or lengths a file does not know, are
// not compared.
void CheckOneTake(const std::vector<std::string>& paths,
                  const std::vector<const capture::FrameSource*>& sources);

}  // namespace meshsteer

#endif  // MESHSTEER_APPS_COMMAND_UTIL_H_
