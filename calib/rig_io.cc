#include "calib/rig_io.h"

#include <Eigen/Core>
#include <Eigen/LU>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <filesystem>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace meshsteer {
namespace {

// Reads a rows x cols numeric matrix field of camera node `node` (index `index`).
Eigen::MatrixXd ReadMatrix(const std::string& path, int index, const cv::FileNode& node,
                           const std::string& field, int rows, int cols) {
  const std::string where = "camera " + std::to_string(index) + ", field '" + field + "'";
  const cv::FileNode f = node[field];
  if (f.empty()) ThrowInputError(path, where, "missing");
  if (f.isMap()) {
    // An !!opencv-matrix: check its declared size against the data before OpenCV allocates it
    // (a corrupt "rows: 99999999" must not become a huge allocation).
    const cv::FileNode r = f["rows"], c = f["cols"], data = f["data"];
    if (!r.isInt() || !c.isInt() || !data.isSeq()) {
      ThrowInputError(path, where, "not an opencv-matrix (rows, cols, data)");
    }
    const long declared = static_cast<long>(static_cast<int>(r)) * static_cast<int>(c);
    if (static_cast<int>(r) <= 0 || static_cast<int>(c) <= 0 || declared != rows * cols ||
        data.size() != static_cast<std::size_t>(rows * cols)) {
      std::ostringstream s;
      s << "expected " << rows << " x " << cols << " values, found " << static_cast<int>(r)
        << " x " << static_cast<int>(c) << " with " << data.size() << " values";
      ThrowInputError(path, where, s.str());
    }
  }
  cv::Mat m;
  try {
    f >> m;
  } catch (const cv::Exception& e) {
    ThrowInputError(path, where, "not a matrix (" + std::string(e.msg) + ")");
  }
  if (m.empty() && f.isSeq()) {  // a plain YAML list is accepted too
    std::vector<double> values;
    f >> values;
    m = cv::Mat(values, true).reshape(1, 1);
  }
  if (m.total() != static_cast<std::size_t>(rows * cols) || m.channels() != 1) {
    std::ostringstream s;
    s << "expected " << rows << " x " << cols << " values, found " << m.rows << " x " << m.cols;
    ThrowInputError(path, where, s.str());
  }
  m = m.reshape(1, rows);
  m.convertTo(m, CV_64F);
  Eigen::MatrixXd e;
  cv::cv2eigen(m, e);
  if (!e.allFinite()) ThrowInputError(path, where, "holds a value that is not finite");
  return e;
}

}  // namespace

CameraRig ReadRig(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) ThrowInputError(path, "", "no such file");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) ThrowInputError(path, "", "cannot open rig file");
  } catch (const cv::Exception& e) {
    ThrowInputError(path, "", "not a readable YAML/XML rig file (" + std::string(e.msg) + ")");
  }
  const cv::FileNode cams = fs["cameras"];
  if (cams.empty() || !cams.isSeq()) ThrowInputError(path, "", "no sequence 'cameras'");
  CameraRig rig;
  int index = 0;
  for (const cv::FileNode& node : cams) {
    const std::string where = "camera " + std::to_string(index);
    if (!node.isMap()) ThrowInputError(path, where, "is not a map");
    RigCamera rc;
    rc.name = node["name"].empty() ? "cam" + std::to_string(index) : std::string(node["name"]);
    const int w = node["image_width"].empty() ? 0 : static_cast<int>(node["image_width"]);
    const int h = node["image_height"].empty() ? 0 : static_cast<int>(node["image_height"]);
    const Eigen::Matrix3d k = ReadMatrix(path, index, node, "camera_matrix", 3, 3);
    const Eigen::Matrix<double, 5, 1> d =
        ReadMatrix(path, index, node, "distortion_coefficients", 1, 5).transpose();
    rc.camera = Camera::FromOpenCv(w, h, k, d);
    const std::string why = rc.camera.Validate();
    if (!why.empty()) ThrowInputError(path, where + " '" + rc.name + "'", why);
    const Eigen::Matrix3d r = ReadMatrix(path, index, node, "R", 3, 3);
    if ((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
        r.determinant() < 0) {
      ThrowInputError(path, where + ", field 'R'", "is not a rotation matrix");
    }
    const Eigen::Vector3d t = ReadMatrix(path, index, node, "T", 3, 1);
    rc.cam_from_world = Rigid3(Eigen::Quaterniond(r).normalized(), t);
    for (const RigCamera& other : rig.cameras) {
      if (other.name == rc.name) ThrowInputError(path, where, "duplicate camera name '" + rc.name + "'");
    }
    rig.cameras.push_back(rc);
    ++index;
  }
  if (rig.cameras.empty()) ThrowInputError(path, "", "'cameras' is empty");
  return rig;
}

void WriteRig(const std::string& path, const CameraRig& rig) {
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "cameras" << "[";
  for (const RigCamera& rc : rig.cameras) {
    cv::Mat k, d, r, t;
    cv::eigen2cv(rc.camera.CameraMatrix(), k);
    const Eigen::Matrix<double, 1, 5> dist = rc.camera.Distortion().transpose();
    cv::eigen2cv(dist, d);
    const Eigen::Matrix3d rot = rc.cam_from_world.rotation.toRotationMatrix();
    cv::eigen2cv(rot, r);
    cv::eigen2cv(rc.cam_from_world.translation, t);
    fs << "{" << "name" << rc.name << "image_width" << rc.camera.width_px() << "image_height"
       << rc.camera.height_px() << "camera_matrix" << k << "distortion_coefficients" << d << "R"
       << r << "T" << t << "}";
  }
  fs << "]";
  const std::string text = fs.releaseAndGetString();
  AtomicOutputFile out(path);
  out.stream() << text;
  out.Commit();
}

}  // namespace meshsteer
