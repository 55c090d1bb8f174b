#include "calib/board.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer::calib {
namespace {

TEST(BoardTest, ParsesInlineSpecs) {
  const Board c = ParseBoardSpec("chessboard:cols=9,rows=6,square=0.025");
  EXPECT_EQ(c.kind, BoardKind::kChessboard);
  EXPECT_EQ(c.cols, 9);
  EXPECT_EQ(c.rows, 6);
  EXPECT_DOUBLE_EQ(c.square_m, 0.025);
  EXPECT_EQ(c.NumPoints(), 54);
  const Board ch =
      ParseBoardSpec("charuco:squares_x=5,squares_y=7,square=0.04,marker=0.03,dict=DICT_4X4_50,legacy=1");
  EXPECT_EQ(ch.kind, BoardKind::kCharuco);
  EXPECT_TRUE(ch.legacy);
  EXPECT_EQ(ch.NumPoints(), 24);
  const Board a = ParseBoardSpec("aprilgrid:rows=6,cols=6,tag=0.088,spacing=0.3,family=tag36h11");
  EXPECT_EQ(a.kind, BoardKind::kAprilGrid);
  EXPECT_EQ(a.NumPoints(), 144);
  EXPECT_DOUBLE_EQ(a.tag_m, 0.088);
}

// The board.yaml that `meshsteer synth` writes (samples/scene) reads as a board file.
TEST(BoardTest, ReadsSynthSceneBoardFiles) {
  testing::TempDir dir;
  std::ofstream(dir / "charuco.yaml") << "# board.yaml (meshsteer synth)\nkind: charuco\nsquares_x: 6\n"
                                         "squares_y: 8\nsquare_m: 0.09\nmarker_m: 0.07\n"
                                         "dictionary: 0   # cv::aruco id\nlayout: opencv-4.6\nmargin_m: 0.03\n";
  const Board ch = ReadBoardFile((dir / "charuco.yaml").string());
  EXPECT_EQ(ch.kind, BoardKind::kCharuco);
  EXPECT_EQ(ch.squares_x, 6);
  EXPECT_EQ(ch.dictionary, "DICT_4X4_50");
  EXPECT_FALSE(ch.legacy);
  std::ofstream(dir / "grid.yaml") << "kind: aprilgrid\nfamily: tag36h11\ncols: 6\nrows: 6\ntag_size_m: 0.088\n"
                                      "spacing_ratio: 0.3\nfirst_id: 0\nmargin_m: 0.03\n";
  const Board a = ReadBoardFile((dir / "grid.yaml").string());
  EXPECT_EQ(a.kind, BoardKind::kAprilGrid);
  EXPECT_DOUBLE_EQ(a.tag_m, 0.088);
  std::ofstream(dir / "chess.yaml") << "kind: chessboard\ninner_cols: 9\ninner_rows: 6\nsquare_m: 0.08\n";
  EXPECT_EQ(ReadBoardFile((dir / "chess.yaml").string()).NumPoints(), 54);
  std::ofstream(dir / "bad.yaml") << "kind: charuco\nsquares_x: 6\nsquares_y: 8\nsquare_m: 0.09\n"
                                     "marker_m: 0.07\ndictionary: 99\n";
  EXPECT_INPUT_ERROR(ReadBoardFile((dir / "bad.yaml").string()), "no OpenCV dictionary number 99");
}

TEST(BoardTest, GeometryFollowsToolboxConventions) {
  const Board c = ParseBoardSpec("chessboard:cols=4,rows=3,square=0.1");
  const Eigen::Matrix3Xd p = c.PointsInBoard();
  EXPECT_TRUE(p.col(5).isApprox(Eigen::Vector3d(0.1, 0.1, 0)));  // r 1, c 1
  const Board ch = ParseBoardSpec("charuco:squares_x=5,squares_y=7,square=0.04,marker=0.03");
  EXPECT_TRUE(ch.PointsInBoard().col(0).isApprox(Eigen::Vector3d(0.04, 0.04, 0)));
  EXPECT_TRUE(ch.PointsInBoard().col(4).isApprox(Eigen::Vector3d(0.04, 0.08, 0)));
  const Board a = ParseBoardSpec("aprilgrid:rows=2,cols=3,tag=0.1,spacing=0.5");
  const Eigen::Matrix3Xd q = a.PointsInBoard();
  // Tag 1 (r 0, c 1): corners at points 2, 3, 9, 8 (2 cols = 6 points per row).
  EXPECT_TRUE(q.col(2).isApprox(Eigen::Vector3d(0.15, 0, 0)));
  EXPECT_TRUE(q.col(3).isApprox(Eigen::Vector3d(0.25, 0, 0)));
  EXPECT_TRUE(q.col(9).isApprox(Eigen::Vector3d(0.25, 0.1, 0)));
}

TEST(BoardTest, SpecRoundTrips) {
  for (const char* spec : {"chessboard:cols=9,rows=6,square=0.025",
                           "charuco:squares_x=6,squares_y=8,square=0.03,marker=0.022,dict=DICT_5X5_100,legacy=1",
                           "aprilgrid:rows=4,cols=5,tag=0.05,spacing=0.25,family=tag36h11,first_id=10"}) {
    const Board b = ParseBoardSpec(spec);
    const Board c = ParseBoardSpec(b.ToSpec());
    EXPECT_EQ(b.ToSpec(), c.ToSpec()) << spec;
  }
}

TEST(BoardTest, FileRoundTripsAndReadsKalibr) {
  testing::TempDir dir;
  const Board b = ParseBoardSpec("charuco:squares_x=5,squares_y=7,square=0.04,marker=0.03,dict=DICT_6X6_250");
  WriteBoardFile((dir / "b.yaml").string(), b);
  EXPECT_EQ(ReadBoardFile((dir / "b.yaml").string()).ToSpec(), b.ToSpec());
  EXPECT_EQ(LoadBoard((dir / "b.yaml").string()).ToSpec(), b.ToSpec());
  std::ofstream((dir / "kalibr.yaml").string())
      << "target_type: 'aprilgrid' # grid type\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n";
  const Board k = ReadBoardFile((dir / "kalibr.yaml").string());
  EXPECT_EQ(k.kind, BoardKind::kAprilGrid);
  EXPECT_DOUBLE_EQ(k.spacing_ratio, 0.3);
}

void ExpectError(const std::string& spec, const std::string& needle) {
  try {
    ParseBoardSpec(spec);
    ADD_FAILURE() << "no error for " << spec;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(BoardTest, ClearErrors) {
  ExpectError("chessboard:cols=9,rows=6", "missing key 'square'");
  ExpectError("chessboard:cols=9,rows=6,square=abc", "expected a number");
  ExpectError("chessboard:cols=9,rows=6,square=0.02,colour=red", "unknown key 'colour'");
  ExpectError("chessboard:cols=1,rows=6,square=0.02", "2..200");
  ExpectError("circles:cols=1", "unknown board type 'circles'");
  ExpectError("charuco:squares_x=5,squares_y=7,square=0.04,marker=0.05", "smaller than square");
  ExpectError("charuco:squares_x=5,squares_y=7,square=0.04,marker=0.03,dict=DICT_9X9", "unknown dictionary");
  ExpectError("charuco:squares_x=20,squares_y=20,square=0.04,marker=0.03,dict=DICT_4X4_50", "holds 50");
  ExpectError("aprilgrid:rows=6,cols=6,tag=0.088,spacing=0.05", "spacing");
  ExpectError("aprilgrid:rows=6,cols=6,tag=0.088,spacing=0.3,family=tag99", "unsupported AprilTag family");
  ExpectError("chessboard:cols=9,rows=6,square=0.02,cols=3", "given twice");
  EXPECT_THROW(LoadBoard("/no/such/board.yaml"), InputError);
  testing::TempDir dir;
  std::ofstream((dir / "bad.yaml").string()) << "type: chessboard\ncols: 9\nrows six\n";
  try {
    ReadBoardFile((dir / "bad.yaml").string());
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace meshsteer::calib
