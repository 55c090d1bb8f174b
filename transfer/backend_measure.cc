// Measurement program for the back end's figures (docs/transfer.md). Not a test: needs the
// Sumner horse unpacked somewhere. Usage:
//   transfer_backend_measure segk FOLDER [K...]        rigid residual vs number of parts
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "transfer/heldout.h"
#include "transfer/mesh_io.h"
#include "transfer/model.h"
#include "transfer/model_heldout.h"
#include "transfer/rigid_fit.h"
#include "transfer/segmentation.h"

using namespace meshsteer;

namespace {

MeshSequence LoadFrames(const std::string& folder, int first, int last) {
  MeshSequence seq = ReadMeshSequence(folder);
  std::vector<Eigen::Matrix3Xd> frames(seq.frames.begin() + (first - 1), seq.frames.begin() + last);
  seq.frames = frames;
  seq.frame_names.clear();
  return seq;
}

int SegK(int argc, char** argv) {
  MeshSequence seq = LoadFrames(argv[2], 1, 24);
  MeshReadOptions read;
  read.base_mesh = "/work/shared/data/sumner-horse-gallop/horse-gallop-reference.obj";
  seq.rest = ReadMeshSequence(argv[2], read).rest;
  const auto nb = VertexNeighbors(seq.topology, seq.num_vertices());
  std::vector<int> ks;
  for (int i = 3; i < argc; ++i) ks.push_back(std::atoi(argv[i]));
  if (ks.empty()) ks = {8, 12, 16, 24};
  for (int k : ks) {
    SegmentationOptions opt;
    opt.num_parts = k;
    SegmentationSummary s;
    SegmentNearRigidParts(opt, seq.RestOrFirstFrame(), seq.frames, nb, &s);
    int min_overlap = 1 << 30;
    for (int o : s.overlap_sizes) min_overlap = std::min(min_overlap, o);
    std::printf("K=%2d parts=%2d rigid residual %.3f %% per coord, %.3f %% per vertex, %zu pairs, "
                "min overlap %d, time %.2f s\n",
                k, s.num_parts, s.rigid_rms_percent, s.rigid_vertex_rms_percent,
                s.overlap_sizes.size(), min_overlap, s.time_s);
  }
  return 0;
}

const char* kSeven[] = {"withers", "sacrum", "head", "hoof_fl", "hoof_fr", "hoof_hl", "hoof_hr"};
const int kSevenVertices[] = {2884, 21, 5229, 2092, 2756, 6543, 7554};

MarkerSpec SevenSpec() {
  MarkerSpec spec;
  for (int i = 0; i < 7; ++i) {
    spec.names.push_back(kSeven[i]);
    spec.vertices.push_back(kSevenVertices[i]);
  }
  spec.reference = std::make_pair(1, 0);
  spec.limbs = {{0, 3}, {0, 4}, {1, 5}, {1, 6}, {0, 2}};
  return spec;
}

// Environment overrides for quick parameter sweeps: MS_<NAME>=value.
double Env(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : fallback;
}

TrainOptions OptionsFromEnv() {
  TrainOptions o;
  o.segmentation.num_parts = static_cast<int>(Env("MS_K", o.segmentation.num_parts));
  o.segmentation.overlap_rings = static_cast<int>(Env("MS_RINGS", o.segmentation.overlap_rings));
  o.shape.max_modes = static_cast<int>(Env("MS_MODES", o.shape.max_modes));
  o.shape.variance_fraction = Env("MS_VARFRAC", o.shape.variance_fraction);
  o.features.positions = Env("MS_FPOS", 1) != 0;
  o.features.lengths = Env("MS_FLEN", 1) != 0;
  o.features.angles = Env("MS_FANG", 1) != 0;
  o.features.directions = Env("MS_FDIR", 0) != 0;
  o.features.template_body_frame = Env("MS_TEMPLATE", o.features.template_body_frame) != 0;
  SynthesisOptions& s = o.synthesis;
  s.iterations = static_cast<int>(Env("MS_ITERS", s.iterations));
  s.greedy_kabsch = Env("MS_GREEDY_KABSCH", s.greedy_kabsch) != 0;
  s.optimize_shape = Env("MS_OPT_SHAPE", s.optimize_shape) != 0;
  s.overlap_weight = Env("MS_W_OVERLAP", s.overlap_weight);
  s.marker_weight = Env("MS_W_MARKER", s.marker_weight);
  s.rotation_weight = Env("MS_W_ROT", s.rotation_weight);
  s.translation_weight = Env("MS_W_TRANS", s.translation_weight);
  s.beta = Env("MS_BETA", s.beta);
  s.register_to_markers = Env("MS_REGISTER", s.register_to_markers) != 0;
  s.rotation_confidence_power = Env("MS_ROTCONF", s.rotation_confidence_power);
  o.max_constraints_per_overlap = static_cast<int>(Env("MS_MAXC", o.max_constraints_per_overlap));
  o.marker_noise = Env("MS_NOISE_SIGMA", o.marker_noise);  // mesh units
  o.estimate_marker_noise = Env("MS_NOISE_ESTIMATE", o.estimate_marker_noise) != 0;
  o.noisy_marker_weight = Env("MS_NOISY_W", o.noisy_marker_weight);
  o.regression.noise_penalty_scale = Env("MS_NOISE_PENALTY", o.regression.noise_penalty_scale);
  o.marker_prior.neighbours = static_cast<int>(Env("MS_PRIOR_K", o.marker_prior.neighbours));
  o.marker_prior.floor = Env("MS_PRIOR_FLOOR", o.marker_prior.floor);
  return o;
}

// RMS% after rigidly aligning each predicted frame to its truth (over all vertices): the part
// of the error that is not a global rigid misplacement.
double AlignedRmsPercent(const HeldOutResult& r) {
  double sse = 0.0;
  long count = 0;
  for (size_t f = 0; f < r.truth.frames.size(); ++f) {
    const Eigen::Matrix3Xd& t = r.truth.frames[f];
    const Eigen::Matrix3Xd& p = r.predicted.frames[f];
    RigidFitAccumulator acc;
    for (Eigen::Index v = 0; v < t.cols(); ++v) acc.Add(p.col(v), t.col(v));
    const Rigid3 fit = acc.Solve();
    for (Eigen::Index v = 0; v < t.cols(); ++v)
      sse += (fit * Eigen::Vector3d(p.col(v)) - t.col(v)).squaredNorm();
    count += 3 * t.cols();
  }
  return 100.0 * std::sqrt(sse / std::max(1L, count)) / BoundingBoxDiagonal(*r.truth.rest);
}

void PrintMetrics(const char* label, const HeldOutResult& r) {
  const auto& m = r.metrics;
  std::printf("%-14s rigidly aligned RMS %.4f %%\n", label, AlignedRmsPercent(r));
  std::printf("%-14s RMS %.4f %%  KG %.3f %%  max %.3f %%  edge %.3f %%  seam %s  jitter %s  "
              "marker mean %s  analysis %.2f s  synth %.3f ms/frame\n",
              label, m.rms_percent, m.kg_percent, m.max_percent, m.edge_percent.value_or(-1),
              m.seam_edge_percent ? std::to_string(*m.seam_edge_percent).c_str() : "-",
              m.jitter_ratio ? std::to_string(*m.jitter_ratio).c_str() : "-",
              m.marker_mean_percent ? std::to_string(*m.marker_mean_percent).c_str() : "-",
              r.analysis_seconds, r.synthesis_ms_per_frame);
  if (std::getenv("MS_PER_FRAME")) {  // RMS% of each held-out frame
    std::printf("%-14s per frame RMS %%:", label);
    for (const FrameMetrics& f : m.per_frame) std::printf(" %.3f", f.rms_percent);
    std::printf("\n");
  }
}

// heldout FOLDER loo|block6 fps16|seven [noise%] [baselines]
int HeldOut(int argc, char** argv) {
  MeshReadOptions read;
  read.base_mesh = "/work/shared/data/sumner-horse-gallop/horse-gallop-reference.obj";
  MeshSequence seq = ReadMeshSequence(argv[2], read);
  HeldOutOptions ho;
  if (!ParseHeldOutProtocol(argv[3], &ho)) return 2;
  ho.first_frame = 1;
  ho.last_frame = 24;
  const std::string markers = argc > 4 ? argv[4] : "fps16";
  ho.noise_percent = argc > 5 ? std::atof(argv[5]) : 0.0;
  // MS_NOISE_TRAIN=0: noise on the driving (test) markers only.
  ho.noise_on_training_markers = Env("MS_NOISE_TRAIN", 1) != 0;
  ho.seed = static_cast<unsigned>(Env("MS_SEED", ho.seed));  // the marker noise's seed
  // MS_NOISE_DRIVE=0: exact driving markers (noise on the training markers only).
  ho.noise_on_driving_markers = Env("MS_NOISE_DRIVE", 1) != 0;
  const bool baselines = argc > 6 && std::string(argv[6]) == "baselines";
  std::vector<int> vertices;
  ModelHeldOutOptions mo;
  mo.train = OptionsFromEnv();
  if (markers == "seven") {
    mo.spec = SevenSpec();
    vertices = mo.spec->vertices;
  } else {
    FarthestPointOptions fp;
    fp.num_samples = 16;
    vertices = FarthestPointSampling(fp, seq.RestOrFirstFrame());
  }
  // Seam edges: the part labels of a model trained on all 24 frames.
  {
    MarkerSpec spec;
    spec.vertices = vertices;
    for (size_t k = 0; k < vertices.size(); ++k) spec.names.push_back("m" + std::to_string(k));
    if (mo.spec) spec = *mo.spec;
    std::vector<Eigen::Matrix3Xd> meshes(seq.frames.begin(), seq.frames.begin() + 24), mk;
    for (const auto& f : meshes) {
      Eigen::Matrix3Xd m(3, vertices.size());
      for (size_t k = 0; k < vertices.size(); ++k) m.col(k) = f.col(vertices[k]);
      mk.push_back(m);
    }
    TrainOptions t = mo.train;
    t.synchronized = true;
    TrainReport rep;
    Model model = TrainModelFromFrames(t, seq.topology, seq.RestOrFirstFrame(), meshes, mk, spec, &rep);
    ho.evaluation.part_labels = model.labels;
    if (std::getenv("MS_REPORT")) std::printf("%s", rep.Format().c_str());
  }
  if (const char* v = std::getenv("MS_NOISE_PERCENT_GIVEN")) {
    // The noise level as an option, in % of d (converted to mesh units).
    mo.train.marker_noise = std::atof(v) / 100.0 * BoundingBoxDiagonal(seq.RestOrFirstFrame());
  }
  const auto r = RunHeldOut(ho, seq, vertices, ModelHeldOutMethod(mo));
  std::printf("protocol %s markers %s noise %.2f %%\n", argv[3], markers.c_str(), ho.noise_percent);
  PrintMetrics("method", r);
  if (baselines) {
    PrintMetrics("global ridge", RunHeldOut(ho, seq, vertices, GlobalRidgeMethod()));
    PrintMetrics("nearest frame", RunHeldOut(ho, seq, vertices, NearestFrameMethod()));
  }
  return 0;
}

// oracle FOLDER: leave-one-out with the true part poses (Kabsch of each part's mean shape to
// the held-out truth) and the truth projected on each part's modes; blended.
int Oracle(int argc, char** argv) {
  MeshReadOptions read;
  read.base_mesh = "/work/shared/data/sumner-horse-gallop/horse-gallop-reference.obj";
  MeshSequence seq = ReadMeshSequence(argv[2], read);
  FarthestPointOptions fp;
  const std::vector<int> vertices = FarthestPointSampling(fp, *seq.rest);
  MarkerSpec spec;
  spec.vertices = vertices;
  for (size_t k = 0; k < vertices.size(); ++k) spec.names.push_back("m" + std::to_string(k));
  TrainOptions t = OptionsFromEnv();
  t.synchronized = true;
  const double d = BoundingBoxDiagonal(*seq.rest);
  double sse = 0.0;
  for (int held = 0; held < 24; ++held) {
    std::vector<Eigen::Matrix3Xd> meshes, mk;
    for (int f = 0; f < 24; ++f) {
      if (f == held) continue;
      meshes.push_back(seq.frames[f]);
      Eigen::Matrix3Xd m(3, vertices.size());
      for (size_t k = 0; k < vertices.size(); ++k) m.col(k) = seq.frames[f].col(vertices[k]);
      mk.push_back(m);
    }
    const Model model = TrainModelFromFrames(t, seq.topology, *seq.rest, meshes, mk, spec);
    const Eigen::Matrix3Xd& truth = seq.frames[held];
    Eigen::Matrix3Xd out = Eigen::Matrix3Xd::Zero(3, truth.cols());
    for (int p = 0; p < model.num_parts(); ++p) {
      const auto& part = model.parts[p];
      const Eigen::Matrix3Xd mean = part.Shape(Eigen::VectorXd::Zero(part.num_modes()));
      RigidFitAccumulator acc;
      for (int i = 0; i < part.num_vertices(); ++i) acc.Add(mean.col(i), truth.col(part.vertices[i]));
      const Rigid3 pose = acc.Solve();
      const Eigen::Matrix3d rt = pose.rotation.conjugate().toRotationMatrix();
      Eigen::VectorXd local(3 * part.num_vertices());
      for (int i = 0; i < part.num_vertices(); ++i)
        local.segment<3>(3 * i) = rt * (truth.col(part.vertices[i]) - pose.translation);
      const Eigen::VectorXd c = part.modes.transpose() * (local - part.mean);
      const Eigen::Matrix3Xd shape = part.Shape(c);
      for (int i = 0; i < part.num_vertices(); ++i)
        out.col(part.vertices[i]) += model.blend_weights[p][i] * (pose * Eigen::Vector3d(shape.col(i)));
    }
    sse += (out - truth).squaredNorm();
  }
  std::printf("oracle (true part poses + projected shape, %d modes max): LOO RMS %.4f %%\n",
              t.shape.max_modes, 100.0 * std::sqrt(sse / (3.0 * seq.num_vertices() * 24)) / d);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s segk FOLDER [K...]\n", argv[0]);
    return 2;
  }
  const std::string cmd = argv[1];
  if (cmd == "segk") return SegK(argc, argv);
  if (cmd == "heldout" && argc >= 4) return HeldOut(argc, argv);
  if (cmd == "oracle") return Oracle(argc, argv);
  std::fprintf(stderr, "unknown command %s\n", cmd.c_str());
  return 2;
}
