#include "transfer/mesh_sequence.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "transfer/mesh_test_util.h"

namespace meshsteer {
namespace {

using ::testing::HasSubstr;

TEST(MeshTopologyTest, FanTriangulationKeepsPolygons) {
  MeshTopology topology;
  topology.AddFace({0, 1, 2});
  topology.AddFace({1, 3, 4, 2});
  topology.AddFace({4, 5, 6, 7, 8});
  EXPECT_EQ(topology.num_faces(), 3);
  EXPECT_EQ(topology.FaceSize(1), 4);
  EXPECT_FALSE(topology.IsTriangleMesh());
  EXPECT_EQ(topology.NumTriangles(), 1 + 2 + 3);
  EXPECT_EQ(topology.MaxVertexIndex(), 8);
  Eigen::Matrix3Xi expected(3, 6);
  expected << 0, 1, 1, 4, 4, 4,  //
      1, 3, 4, 5, 6, 7,          //
      2, 4, 2, 6, 7, 8;
  EXPECT_EQ(topology.Triangles(), expected);
  const MeshTopology triangles = MeshTopology::FromTriangles(expected);
  EXPECT_TRUE(triangles.IsTriangleMesh());
  EXPECT_EQ(triangles.Triangles(), expected);
}

TEST(MeshTopologyTest, EmptyTopologyIsAPointSet) {
  MeshTopology topology;
  EXPECT_TRUE(topology.empty());
  EXPECT_FALSE(topology.IsTriangleMesh());
  EXPECT_EQ(topology.Triangles().cols(), 0);
  EXPECT_EQ(topology.MaxVertexIndex(), -1);
  EXPECT_NO_THROW(ValidateTopology(topology, 0, "x", ""));
}

TEST(MeshSequenceTest, WavyGridIsValid) {
  const MeshSequence sequence = testing::MakeWavyGrid();
  EXPECT_NO_THROW(ValidateMeshSequence(sequence, "grid"));
  EXPECT_EQ(sequence.num_vertices(), 20);
  EXPECT_EQ(sequence.num_frames(), 5);
  EXPECT_EQ(&sequence.RestOrFirstFrame(), &sequence.frames[0]);
}

void ExpectInvalid(const MeshSequence& sequence, const std::string& fragment) {
  try {
    ValidateMeshSequence(sequence, "seq.obj");
    ADD_FAILURE() << "expected InputError containing '" << fragment << "'";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("seq.obj"));
    EXPECT_THAT(e.what(), HasSubstr(fragment));
  }
}

TEST(MeshSequenceTest, ValidationNamesTheProblem) {
  MeshSequence sequence = testing::MakeWavyGrid();
  ExpectInvalid(MeshSequence{}, "no frames");

  MeshSequence bad_index = sequence;
  bad_index.topology.AddFace({0, 1, 20});
  ExpectInvalid(bad_index, "face 17");

  MeshSequence small_face = sequence;
  small_face.topology.AddFace({0, 1});
  ExpectInvalid(small_face, "expected at least 3");

  MeshSequence nan_frame = sequence;
  nan_frame.frames[2](1, 7) = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(nan_frame, "frame 3: vertex 7");

  MeshSequence inf_rest = sequence;
  inf_rest.rest = sequence.frames[0];
  (*inf_rest.rest)(0, 0) = std::numeric_limits<double>::infinity();
  ExpectInvalid(inf_rest, "rest pose");

  MeshSequence short_frame = sequence;
  short_frame.frames[4].conservativeResize(3, 19);
  ExpectInvalid(short_frame, "frame 5: 19 vertices, expected 20");

  MeshSequence names = sequence;
  names.frame_names = {"a"};
  ExpectInvalid(names, "1 frame names for 5 frames");

  MeshSequence rate = sequence;
  rate.rate_hz = -1;
  ExpectInvalid(rate, "frame rate");
}

TEST(MeshSequenceTest, BoundingBoxDiagonal) {
  Eigen::Matrix3Xd cube(3, 2);
  cube << 0, 1, 0, 2, 0, 2;
  EXPECT_DOUBLE_EQ(BoundingBoxDiagonal(cube), 3.0);
  EXPECT_EQ(BoundingBoxDiagonal(Eigen::Matrix3Xd(3, 0)), 0.0);
}

}  // namespace
}  // namespace meshsteer
