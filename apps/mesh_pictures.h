// Pictures of meshes for the commands that report (train --report, animate --contact-sheet):
// shaded, z-buffered renders through the synthetic world's software renderer
// (samples/render), parts coloured by label, skeleton overlays, contact sheets (rows of frames
// as in the paper's Figure 5) and a simple line plot.
#ifndef MESHSTEER_APPS_MESH_PICTURES_H_
#define MESHSTEER_APPS_MESH_PICTURES_H_

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera_rig.h"
#include "transfer/mesh_sequence.h"

namespace meshsteer {

struct MeshView {
  int width = 480;
  int height = 360;
  double azimuth_deg = 90.0;    // around the up axis; 90 = looking along -x (a side view)
  double elevation_deg = 12.0;  // above the horizon
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  // the mesh's up axis
  double radius = 0.0;  // > 0: frame a sphere of this radius about the points' centre
};

// A pinhole camera that frames all of `points` (3 x N; e.g. every frame of a sequence, so that
// a row of frames shares one camera) from the view's direction, in the mesh's coordinates.
RigCamera FrameMeshCamera(const MeshView& view, const Eigen::Matrix3Xd& points);

// A shaded picture (BGR, view.width x view.height) of one mesh frame. With `vertex_labels`
// (one per vertex, >= 0) each triangle takes the colour of its first vertex's label.
cv::Mat RenderMeshPicture(const MeshView& view, const RigCamera& camera,
                          const MeshTopology& topology, const Eigen::Matrix3Xd& vertices,
                          const std::vector<int>* vertex_labels = nullptr);

// Distinct colours for part labels (BGR in [0, 255] and RGB in [0, 1]).
cv::Scalar LabelColourBgr(int label);
Eigen::Vector3f LabelColourRgb(int label);

// Pixel of a mesh-space point in a picture made with `camera` (NaN if behind it).
Eigen::Vector2d ProjectToPicture(const RigCamera& camera, const Eigen::Vector3d& point);

// `count` frames of `sequence` evenly spread (first and last included), each rendered with a
// camera centred on that frame (size from view.radius, or from the first frame), coloured by
// `labels` if given.
std::vector<cv::Mat> RenderFrameRow(const MeshView& view, const MeshSequence& sequence, int count,
                                    const std::vector<int>* labels = nullptr);

// Rows of equally sized pictures with a title above each row; every row is padded to the
// longest. Throws InputError if there are no pictures.
cv::Mat ContactSheet(const std::vector<std::vector<cv::Mat>>& rows,
                     const std::vector<std::string>& row_titles);

// A line plot of y against x (one or more series, same length as x) with axes and labels.
cv::Mat LinePlot(const std::vector<double>& x, const std::vector<std::vector<double>>& series,
                 const std::vector<std::string>& series_names, const std::string& x_label,
                 const std::string& y_label, int width = 640, int height = 360);

// Writes a PNG atomically; throws InputError naming the file on failure.
void WritePng(const std::string& path, const cv::Mat& image);

}  // namespace meshsteer

#endif  // MESHSTEER_APPS_MESH_PICTURES_H_
