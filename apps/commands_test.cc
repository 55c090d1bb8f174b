// End-to-end tests of the meshsteer program: exit status, one-line errors, no partial output.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include "apps/commands.h"
#include "core/error.h"
#include "samples/builtin/sample_data.h"
#include "tests/testing/testing.h"
#include "transfer/evaluation.h"
#include "transfer/mesh_io.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

using RunResult = testing::ProgramResult;
using testing::CountLines;

std::string Slurp(const fs::path& p) { return testing::ReadTextFile(p); }

// Runs the meshsteer binary with `args` (shell-quoted by the caller).
RunResult RunMeshsteer(const testing::TempDir& dir, const std::string& args) {
  return testing::RunProgram(dir.path(), std::string("'") + MESHSTEER_BINARY + "' " + args);
}

double RmsPercent(const std::string& truth, const std::string& pred) {
  EvaluationOptions e;
  e.per_frame = false;
  return Evaluate(e, ReadMeshSequence(truth), ReadMeshSequence(pred)).rms_percent;
}

TEST(Meshsteer, DemoWritesEveryFormatAndInfoReadsThem) {
  testing::TempDir dir;
  const std::string out = (dir / "demo").string();
  const RunResult demo = RunMeshsteer(dir, "demo -o '" + out + "'");
  ASSERT_EQ(demo.status, 0) << demo.err;
  for (const char* f : {"tube.glb", "tube.pc2", "tube_obj/000001.obj", "tube_ply/000048.ply",
                        "markers.c3d", "markers.trc", "markers.csv", "horse.msm", "horse_trot.glb",
                        "horse_trot_obj/000090.obj", "contact_sheet.png", "summary.txt",
                        "train_report/segmentation.png", "train_report/frame_fit.png",
                        // part 2: rendered videos through meshsteer run
                        "run/rig.yaml", "run/calibration/report.md", "run/markers.c3d",
                        "run/animation.glb", "run/animation_obj/000090.obj",
                        "run/contact_sheet.png", "run/preview.mp4", "run/report.md"}) {
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  }
  // The steered trot against its true mesh (measured 0.447 RMS%; global ridge 1.503, nearest
  // frame 2.248 on the same frames, both printed in summary.txt).
  EXPECT_LT(RmsPercent(out + "/scenes/trot/mesh", out + "/horse_trot.glb"), 0.6);
  const std::string summary = Slurp(fs::path(out) / "summary.txt");
  EXPECT_NE(summary.find("global ridge"), std::string::npos) << summary;
  // Part 2's stage errors (measured: cameras within 19.1 mm, mesh 2.86 % against 2.13 % from
  // the exact markers; docs/end-to-end.md).
  EXPECT_NE(summary.find("end to end: mesh RMS"), std::string::npos) << summary;
  EXPECT_NE(summary.find("calibration (gauge fixed by the cameras)"), std::string::npos) << summary;
  const RunResult info = RunMeshsteer(dir, "info '" + out + "/markers.c3d' '" + out + "/tube.glb' '" + out +
                                      "/tube_obj' '" + out + "/tube.pc2' --base-mesh '" + out +
                                      "/tube_base.obj'");
  ASSERT_EQ(info.status, 0) << info.err;
  EXPECT_NE(info.out.find("markers:   5"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("frames:    48"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("tip"), std::string::npos) << info.out;
}

TEST(Meshsteer, ConvertRoundTripsMarkersAndMeshes) {
  testing::TempDir dir;
  ASSERT_EQ(RunMeshsteer(dir, "demo --formats-only -o '" + (dir / "d").string() + "'").status, 0);
  const std::string d = (dir / "d").string();
  ASSERT_EQ(RunMeshsteer(dir, "convert '" + d + "/markers.csv' '" + d + "/m2.c3d'").status, 0);
  ASSERT_EQ(RunMeshsteer(dir, "convert '" + d + "/m2.c3d' '" + d + "/m3.trc'").status, 0);
  const MarkerTrajectories a = ReadMarkers(d + "/markers.csv"), b = ReadMarkers(d + "/m3.trc");
  EXPECT_LT(MaxAbsDifference(a, b), 1e-6);  // float32 in C3D: micrometres at metre scale
  ASSERT_EQ(RunMeshsteer(dir, "convert '" + d + "/tube_obj' '" + d + "/t.glb'").status, 0);
  const RunResult back = RunMeshsteer(dir, "convert '" + d + "/t.glb' '" + d + "/t_frames' --format ply");
  ASSERT_EQ(back.status, 0) << back.err;
  EXPECT_TRUE(fs::exists(fs::path(d) / "t_frames" / "000048.ply"));
  // Refuses to overwrite without --force, replaces with it.
  const RunResult again = RunMeshsteer(dir, "convert '" + d + "/t.glb' '" + d + "/t_frames' --format ply");
  EXPECT_NE(again.status, 0);
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
  EXPECT_EQ(RunMeshsteer(dir, "convert '" + d + "/t.glb' '" + d + "/t_frames' --format ply --force").status, 0);
}

TEST(Meshsteer, BadInputGivesOneLineAndNoOutput) {
  testing::TempDir dir;
  ASSERT_EQ(RunMeshsteer(dir, "demo --formats-only -o '" + (dir / "d").string() + "'").status, 0);
  // A truncated C3D file.
  auto bytes = testing::ReadFileBytes(dir / "d" / "markers.c3d");
  bytes.resize(bytes.size() / 3);
  testing::WriteFileBytes(dir / "broken.c3d", bytes);
  const RunResult r = RunMeshsteer(dir, "convert '" + (dir / "broken.c3d").string() + "' '" +
                                   (dir / "out.csv").string() + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("broken.c3d"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out.csv"));
  // A missing file, an unknown type.
  const RunResult missing = RunMeshsteer(dir, "info '" + (dir / "nope.trc").string() + "'");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.err.find("nope.trc"), std::string::npos) << missing.err;
  std::ofstream(dir / "x.unknown") << "hello";
  EXPECT_EQ(RunMeshsteer(dir, "info '" + (dir / "x.unknown").string() + "'").status, 1);
  // A multi-frame sequence cannot go into one OBJ file.
  const RunResult one = RunMeshsteer(dir, "convert '" + (dir / "d" / "tube.glb").string() + "' '" +
                                     (dir / "one.obj").string() + "'");
  EXPECT_EQ(one.status, 1);
  EXPECT_NE(one.err.find("folder"), std::string::npos) << one.err;
  EXPECT_FALSE(fs::exists(dir / "one.obj"));
}

TEST(Meshsteer, CommandLineErrors) {
  testing::TempDir dir;
  EXPECT_NE(RunMeshsteer(dir, "").status, 0);
  EXPECT_NE(RunMeshsteer(dir, "frobnicate").status, 0);
  EXPECT_EQ(RunMeshsteer(dir, "convert --help").status, 0);
  // live without its required options: CLI11's usage error names what is missing.
  const RunResult live = RunMeshsteer(dir, "live --camera x");
  EXPECT_NE(live.status, 0);
  EXPECT_NE(live.err.find("--rig"), std::string::npos) << live.err;
}

TEST(Meshsteer, SynthWritesASceneAndRejectsBadSceneFiles) {
  testing::TempDir dir;
  const RunResult list = RunMeshsteer(dir, "synth --list");
  ASSERT_EQ(list.status, 0) << list.err;
  EXPECT_NE(list.out.find("horse-trot-3cam"), std::string::npos);
  const std::string out = (dir / "scene").string();
  const RunResult r = RunMeshsteer(dir, "synth --preset smoke-tiny -o '" + out + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"cam0.avi", "cam1_timestamps.csv", "rig.yaml", "mesh/000001.obj",
                        "markers.csv", "markers.yaml", "truth2d/cam0.csv", "README.md"}) {
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  }
  // The scene's files read back through the other commands.
  const RunResult info = RunMeshsteer(dir, "info '" + out + "/markers.csv' '" + out + "/rig.yaml' '" + out + "/mesh'");
  EXPECT_EQ(info.status, 0) << info.err;
  // The truth scored against itself: no error, and every value is either a marker-frame that
  // 2+ cameras see (all of which are "tracked") or one that fewer see. (smoke-tiny's 320 x 180
  // cameras see few markers together; the track test scores real tracking.)
  const RunResult self = RunMeshsteer(dir, "eval-markers --scene '" + out + "' --pred '" + out + "/markers.csv'");
  ASSERT_EQ(self.status, 0) << self.err;
  std::smatch all;
  ASSERT_TRUE(std::regex_search(
      self.out, all,
      std::regex(R"(\| all \| ([0-9]+) \| ([0-9.]+) \| [0-9.]+ \| 0 \| ([0-9]+) / ([0-9]+) = [^|]+\| [^|]+\| ([0-9]+) \|)")))
      << self.out;
  EXPECT_GT(std::stoi(all[1]), 0) << self.out;
  EXPECT_EQ(all[2], "0.000");
  EXPECT_EQ(all[3], all[4]) << self.out;
  EXPECT_EQ(std::stoi(all[3]) + std::stoi(all[5]), std::stoi(all[1])) << self.out;
  const RunResult not_scene = RunMeshsteer(dir, "eval-markers --scene '" + (dir / "d").string() + "' --pred '" + out + "/markers.csv'");
  EXPECT_EQ(not_scene.status, 1);
  EXPECT_NE(not_scene.err.find("markers.csv"), std::string::npos) << not_scene.err;
  std::ofstream(dir / "bad.yaml") << "preset: smoke-tiny\nfps: -30\n";
  const RunResult bad = RunMeshsteer(dir, "synth --scene '" + (dir / "bad.yaml").string() + "' -o '" + (dir / "b").string() + "'");
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find("fps"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "b"));
  EXPECT_EQ(RunMeshsteer(dir, "synth --preset no-such-preset -o '" + (dir / "c").string() + "'").status, 1);
}

TEST(Meshsteer, EvalComparesSequences) {
  testing::TempDir dir;
  ASSERT_EQ(RunMeshsteer(dir, "demo --formats-only -o '" + (dir / "d").string() + "'").status, 0);
  const std::string d = (dir / "d").string();
  const RunResult same = RunMeshsteer(dir, "eval --truth '" + d + "/tube_obj' --pred '" + d + "/tube.glb' --json");
  ASSERT_EQ(same.status, 0) << same.err;
  EXPECT_NE(same.out.find("rms_percent"), std::string::npos) << same.out;
  const RunResult mismatch = RunMeshsteer(dir, "eval --truth '" + d + "/tube_obj' --pred '" + d + "/tube_base.obj'");
  EXPECT_EQ(mismatch.status, 1);
}

// The built-in tube written as OBJ frames, with `frames` frames over one bending cycle.
std::string WriteTube(const testing::TempDir& dir, const std::string& name, int frames) {
  SampleTubeOptions o;
  o.num_frames = frames;
  const std::string path = (dir / name).string();
  WriteMeshSequence(path, MakeSampleTube(o), MeshFormat::kObj, {});
  return path;
}

// The tube's five markers (SampleTubeMarkers' vertices) as a spec without a graph.
std::string WriteTubeSpec(const testing::TempDir& dir) {
  const SampleTubeOptions o;
  std::ofstream spec(dir / "tube_spec.yaml");
  spec << "markers:\n";
  const char* names[] = {"base", "low", "middle", "high", "tip"};
  for (int i = 0; i < 5; ++i) spec << "  " << names[i] << ": " << (o.rings - 1) * i / 4 * o.segments << "\n";
  return (dir / "tube_spec.yaml").string();
}

TEST(Meshsteer, TrainAndAnimateSynchronizedTube) {
  testing::TempDir dir;
  const std::string tube = WriteTube(dir, "tube", 48);
  const std::string spec = WriteTubeSpec(dir);
  const std::string markers = (dir / "markers.csv").string();
  const RunResult mfm = RunMeshsteer(dir, "markers-from-mesh --mesh '" + tube + "' --spec '" + spec + "' -o '" + markers + "'");
  ASSERT_EQ(mfm.status, 0) << mfm.err;
  EXPECT_NE(mfm.out.find("48 frames, 5 markers"), std::string::npos) << mfm.out;
  const std::string model = (dir / "tube.msm").string();
  const std::string report = (dir / "report").string();
  const RunResult train = RunMeshsteer(dir, "train --mesh '" + tube + "' --markers '" + markers + "' --spec '" +
                                                spec + "' --synchronized --parts 4 --up x -o '" + model + "' --report '" + report + "'");
  ASSERT_EQ(train.status, 0) << train.err;
  EXPECT_NE(train.out.find("4 parts"), std::string::npos) << train.out;
  EXPECT_NE(train.out.find("derived from the skeleton"), std::string::npos) << train.out;
  for (const char* f : {"report.txt", "segmentation.png", "skeleton.png", "training_frames.png"}) {
    ASSERT_TRUE(fs::exists(fs::path(report) / f)) << f;
    EXPECT_GT(fs::file_size(fs::path(report) / f), std::string(f).find(".png") != std::string::npos ? 2000u : 200u) << f;
  }
  // Training twice onto the same file needs --force.
  const RunResult again = RunMeshsteer(dir, "train --mesh '" + tube + "' --markers '" + markers + "' --spec '" + spec +
                                                "' --synchronized -o '" + model + "'");
  EXPECT_EQ(again.status, 1);
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;

  const std::string out = (dir / "out.glb").string();
  const RunResult animate = RunMeshsteer(dir, "animate --model '" + model + "' --markers '" + markers + "' -o '" + out + "'");
  ASSERT_EQ(animate.status, 0) << animate.err;
  EXPECT_NE(animate.out.find("synthesised 48 frames"), std::string::npos) << animate.out;
  EXPECT_NE(animate.out.find("plausibility"), std::string::npos) << animate.out;
  // The training motion itself comes back closely (measured 0.0xx RMS%; the tube's d is 1.0 m).
  EXPECT_LT(RmsPercent(tube, out), 0.5);

  // 10 % of the marker values missing: filled (moved with the nearest markers, or held),
  // flagged, and still a sound mesh.
  const std::string holey = (dir / "holey.csv").string();
  ASSERT_EQ(RunMeshsteer(dir, "markers-from-mesh --mesh '" + tube + "' --spec '" + spec + "' --dropout 0.1 --seed 3 -o '" + holey + "'").status, 0);
  const std::string out2 = (dir / "holey_frames").string();
  const RunResult filled = RunMeshsteer(dir, "animate --model '" + model + "' --markers '" + holey + "' -o '" + out2 + "'");
  ASSERT_EQ(filled.status, 0) << filled.err;
  EXPECT_NE(filled.out.find("missing marker values filled"), std::string::npos) << filled.out;
  EXPECT_NE(filled.out.find("moved with their nearest markers"), std::string::npos) << filled.out;
  EXPECT_TRUE(fs::exists(fs::path(out2) / "000048.obj"));
  EXPECT_LT(RmsPercent(tube, out2), 3.0);
}

TEST(Meshsteer, TrainOnOneTimingAnimateAnother) {
  // Not synchronized: the markers of a 37-frame bending cycle train the frame fit of a 48-frame
  // mesh cycle; the 37-frame markers then drive the model and are compared with the true
  // 37-frame tube.
  testing::TempDir dir;
  const std::string tube48 = WriteTube(dir, "tube48", 48);
  const std::string tube37 = WriteTube(dir, "tube37", 37);
  const std::string spec = WriteTubeSpec(dir);
  const std::string markers = (dir / "m37.c3d").string();
  ASSERT_EQ(RunMeshsteer(dir, "markers-from-mesh --mesh '" + tube37 + "' --spec '" + spec + "' -o '" + markers + "'").status, 0);
  const std::string model = (dir / "tube.msm").string();
  const std::string report = (dir / "report").string();
  const RunResult train = RunMeshsteer(dir, "train --mesh '" + tube48 + "' --markers '" + markers + "' --spec '" +
                                                spec + "' --parts 4 --up x -o '" + model + "' --report '" + report + "'");
  ASSERT_EQ(train.status, 0) << train.err;
  EXPECT_NE(train.out.find("pose adaption"), std::string::npos) << train.out;
  EXPECT_TRUE(fs::exists(fs::path(report) / "frame_fit.png"));
  const std::string out = (dir / "out37").string();
  const RunResult animate = RunMeshsteer(dir, "animate --model '" + model + "' --markers '" + markers + "' -o '" + out + "'");
  ASSERT_EQ(animate.status, 0) << animate.err;
  EXPECT_LT(RmsPercent(tube37, out), 1.0);
}

TEST(Meshsteer, TransferCommandsRejectBadInput) {
  testing::TempDir dir;
  const std::string tube = WriteTube(dir, "tube", 12);
  const std::string spec = WriteTubeSpec(dir);
  const std::string markers = (dir / "markers.trc").string();
  ASSERT_EQ(RunMeshsteer(dir, "markers-from-mesh --mesh '" + tube + "' --spec '" + spec + "' -o '" + markers + "'").status, 0);
  // A spec vertex beyond the mesh.
  std::ofstream(dir / "far.yaml") << "markers:\n  a: 0\n  b: 99999\n";
  const RunResult far = RunMeshsteer(dir, "train --mesh '" + tube + "' --markers '" + markers + "' --spec '" +
                                              (dir / "far.yaml").string() + "' -o '" + (dir / "m").string() + "'");
  EXPECT_EQ(far.status, 1);
  EXPECT_NE(far.err.find("99999"), std::string::npos) << far.err;
  EXPECT_FALSE(fs::exists(dir / "m"));
  // A spec marker the marker file lacks.
  std::ofstream(dir / "other.yaml") << "markers:\n  base: 0\n  elbow: 100\n  tip: 960\n";
  const RunResult lacks = RunMeshsteer(dir, "train --mesh '" + tube + "' --markers '" + markers + "' --spec '" +
                                                (dir / "other.yaml").string() + "' -o '" + (dir / "m").string() + "'");
  EXPECT_EQ(lacks.status, 1);
  EXPECT_NE(lacks.err.find("elbow"), std::string::npos) << lacks.err;
  // A limb that is not a path.
  std::ofstream(dir / "limb.yaml") << "markers:\n  base: 0\n  tip: 960\nlimbs:\n  - [base, base]\n";
  EXPECT_EQ(RunMeshsteer(dir, "train --mesh '" + tube + "' --markers '" + markers + "' --spec '" +
                                  (dir / "limb.yaml").string() + "' -o '" + (dir / "m").string() + "'").status, 1);
  // A corrupt model file.
  std::ofstream(dir / "bad.msm") << "MSHSTEER not really";
  const RunResult bad = RunMeshsteer(dir, "animate --model '" + (dir / "bad.msm").string() + "' --markers '" + markers +
                                              "' -o '" + (dir / "o.glb").string() + "'");
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find("bad.msm"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "o.glb"));
  // markers-from-mesh: neither spec nor count; noise given twice.
  EXPECT_EQ(RunMeshsteer(dir, "markers-from-mesh --mesh '" + tube + "' -o '" + (dir / "x.csv").string() + "'").status, 1);
  EXPECT_EQ(RunMeshsteer(dir, "markers-from-mesh --mesh '" + tube + "' --num-markers 4 --noise 1 --noise-abs 0.1 -o '" +
                                  (dir / "x.csv").string() + "'").status, 1);
  EXPECT_FALSE(fs::exists(dir / "x.csv"));
}

TEST(Meshsteer, MarkersFromMeshWithFarthestPointsNoiseAndSpec) {
  testing::TempDir dir;
  const std::string tube = WriteTube(dir, "tube", 10);
  const std::string exact = (dir / "exact.csv").string(), noisy = (dir / "noisy.csv").string();
  const std::string spec = (dir / "fps.yaml").string();
  const RunResult r = RunMeshsteer(dir, "markers-from-mesh --mesh '" + tube + "' --num-markers 6 --write-spec '" + spec +
                                            "' -o '" + exact + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(RunMeshsteer(dir, "markers-from-mesh --mesh '" + tube + "' --spec '" + spec + "' --noise 1 --seed 5 -o '" + noisy + "'").status, 0);
  const MarkerTrajectories a = ReadMarkers(exact), b = ReadMarkers(noisy);
  ASSERT_EQ(a.num_markers(), 6);
  ASSERT_EQ(b.num_markers(), 6);
  // sigma = 1 % of d per coordinate; d of the tube (1 m tall, 0.12 m wide, bending) ~ 1.0-1.2 m.
  double sum = 0;
  int n = 0;
  for (int f = 0; f < a.num_frames(); ++f)
    for (int k = 0; k < 6; ++k, ++n) sum += (a.position(f, k) - b.position(f, k)).squaredNorm() / 3.0;
  const double sigma = std::sqrt(sum / n);
  EXPECT_GT(sigma, 0.007);
  EXPECT_LT(sigma, 0.016);
}

TEST(Meshsteer, EvalHeldOutPutsTheModelBesideTheBaselines) {
  testing::TempDir dir;
  const std::string tube = WriteTube(dir, "tube", 24);
  const std::string spec = WriteTubeSpec(dir);
  const RunResult r = RunMeshsteer(dir, "eval --heldout --mesh '" + tube + "' --spec '" + spec + "' --protocol block6 --up x");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("meshsteer"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("global ridge"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nearest frame"), std::string::npos) << r.out;
}

// Reads a CSV with a header row into rows of fields (no quoted commas in these files).
std::vector<std::vector<std::string>> ReadCsv(const fs::path& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream s(line);
    for (std::string f; std::getline(s, f, ',');) fields.push_back(f);
    rows.push_back(fields);
  }
  return rows;
}

TEST(Meshsteer, DetectFindsRenderedTagsAtTheirTrueCentres) {
  testing::TempDir dir;
  const std::string scene = (dir / "scene").string();
  ASSERT_EQ(RunMeshsteer(dir, "synth --preset horse-trot-3cam --frames 2 -o '" + scene + "'").status, 0);
  const std::string csv = (dir / "det.csv").string();
  const RunResult r = RunMeshsteer(dir, "detect '" + scene + "/cam0.avi' '" + scene + "/cam1.avi' -o '" + csv + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "source,frame,id,quality,x0,y0,x1,y1,x2,y2,x3,y3");
  // Every detection's centre (mean of its corners) lies at a visible marker centre of the
  // written ground truth, same camera and frame (MJPEG and blur on: within 0.5 px).
  int checked = 0;
  for (const auto& row : ReadCsv(csv)) {
    ASSERT_EQ(row.size(), 12u);
    const std::string cam = fs::path(row[0]).stem().string();
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int k = 0; k < 4; ++k) c += Eigen::Vector2d(std::stod(row[4 + 2 * k]), std::stod(row[5 + 2 * k])) / 4.0;
    double best = 1e9;
    for (const auto& t : ReadCsv(fs::path(scene) / "truth2d" / (cam + ".csv"))) {
      if (t[0] != row[1] || t[2] != "0" || t[5] != "1") continue;
      best = std::min(best, (Eigen::Vector2d(std::stod(t[3]), std::stod(t[4])) - c).norm());
    }
    EXPECT_LT(best, 0.5) << cam << " frame " << row[1] << " tag " << row[2];
    ++checked;
  }
  EXPECT_GE(checked, 4) << r.out;  // measured: 8 + 6 tags in 3 frames of cam0 and cam1
  // A missing input fails before anything is written.
  const RunResult missing = RunMeshsteer(dir, "detect '" + (dir / "nope.avi").string() + "' -o '" + (dir / "x.csv").string() + "'");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.err.find("nope.avi"), std::string::npos) << missing.err;
  EXPECT_FALSE(fs::exists(dir / "x.csv"));
  EXPECT_EQ(RunMeshsteer(dir, "detect '" + scene + "/cam0.avi' --family tag99 -o '" + (dir / "y.csv").string() + "'").status, 1);
}

TEST(Commands, ClassifyPath) {
  testing::TempDir dir;
  EXPECT_EQ(ClassifyPath("a.C3D"), FileKind::kMarkers);
  EXPECT_EQ(ClassifyPath("a.glb"), FileKind::kMesh);
  EXPECT_EQ(ClassifyPath(dir.path().string()), FileKind::kMesh);
  EXPECT_EQ(ClassifyPath("rig.yaml"), FileKind::kRig);
  EXPECT_EQ(ClassifyPath("a.doc"), FileKind::kUnknown);
}

}  // namespace
}  // namespace meshsteer
