#include "core/formats/c3d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/marker_trajectories.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

using Bytes = std::vector<std::uint8_t>;

MarkerTrajectories Parse(const Bytes& bytes, C3dInfo* info = nullptr) {
  return ParseC3d(bytes.data(), bytes.size(), "test.c3d", info);
}

// The message of the InputError that parsing `bytes` throws; fails the test if it throws
// nothing or anything else.
std::string ParseErrorMessage(const Bytes& bytes) {
  try {
    Parse(bytes);
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no error";
  return "";
}

// Little-endian 16-bit word at `at` (Intel files).
void PokeU16(Bytes& b, std::size_t at, unsigned v) {
  b[at] = static_cast<std::uint8_t>(v & 0xff);
  b[at + 1] = static_cast<std::uint8_t>((v >> 8) & 0xff);
}

// Where a parameter record of an Intel file lies (found by walking the chain).
struct Record {
  std::size_t start = 0;    // name length byte
  std::size_t pointer = 0;  // next-record pointer
  std::size_t data = 0;     // first data byte
};

Record FindRecord(const Bytes& b, int group_id, const std::string& name) {
  std::size_t pos = (static_cast<std::size_t>(b[0]) - 1) * 512 + 4;
  while (pos + 2 < b.size()) {
    const int n = std::abs(static_cast<std::int8_t>(b[pos]));
    const int id = static_cast<std::int8_t>(b[pos + 1]);
    if (n == 0) break;
    const std::size_t pointer = pos + 2 + n;
    const int next = static_cast<std::int16_t>(b[pointer] | b[pointer + 1] << 8);
    if (id == group_id && std::string(b.begin() + pos + 2, b.begin() + pos + 2 + n) == name) {
      return {pos, pointer, pointer + 4 + b[pointer + 3]};
    }
    if (next <= 0) break;
    pos = pointer + next;
  }
  ADD_FAILURE() << "parameter " << name << " not found";
  return {};
}

constexpr int kPointGroup = 1;  // group ids used by WriteC3d

// Synthetic trajectories: `num_markers` markers around a standing-human-sized box, noise, about
// 10% missing values, marker 1 missing throughout. Metres.
MarkerTrajectories MakeSynthetic(int num_markers, int num_frames, double rate_hz,
                                 double first_time_s, std::uint32_t seed) {
  std::vector<std::string> names;
  for (int m = 0; m < num_markers; ++m) names.push_back("Actor:M" + std::to_string(m));
  MarkerTrajectories t(names, num_frames, 0.0);
  t.SetRate(rate_hz, first_time_s);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> box(-2.0, 2.0);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int m = 0; m < num_markers; ++m) {
    const Eigen::Vector3d base(box(rng), box(rng), 1.0 + 0.5 * box(rng));
    for (int f = 0; f < num_frames; ++f) {
      if (m == 1 || unit(rng) < 0.1) continue;
      const Eigen::Vector3d drift(0.3 * std::sin(0.1 * f + m), 0.2 * std::cos(0.05 * f), 0.0);
      t.Set(f, m, base + drift + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
  }
  return t;
}

// Writes `t` to a temporary file and returns the bytes.
Bytes WriteToBytes(const MarkerTrajectories& t) {
  meshsteer::testing::TempDir dir;
  const std::string path = (dir / "out.c3d").string();
  WriteC3d(path, t);
  return meshsteer::testing::ReadFileBytes(path);
}

// Same names, frame count, validity mask and rate; largest coordinate difference returned.
double CompareTrajectories(const MarkerTrajectories& a, const MarkerTrajectories& b,
                           const std::string& label) {
  EXPECT_EQ(a.names(), b.names()) << label;
  EXPECT_EQ(a.num_frames(), b.num_frames()) << label;
  EXPECT_EQ(a.rate_hz(), b.rate_hz()) << label;
  if (a.names() != b.names() || a.num_frames() != b.num_frames()) return INFINITY;
  int mask_differences = 0;
  for (int f = 0; f < a.num_frames(); ++f) {
    for (int m = 0; m < a.num_markers(); ++m) mask_differences += a.valid(f, m) != b.valid(f, m);
  }
  EXPECT_EQ(mask_differences, 0) << label;
  if (a.num_frames() > 0) {
    EXPECT_EQ(a.timestamp_s(0), b.timestamp_s(0)) << label;
  }
  return MaxAbsDifference(a, b);
}

// ---------------------------------------------------------------------------------------------
// Real files: every encoding of one c3d.org sample decodes to the same trajectories.

struct Encoding {
  const char* file;
  C3dProcessor processor;
  bool float_data;
};

void CheckSixEncodings(const std::filesystem::path& folder, const std::vector<Encoding>& files,
                       int expected_markers, int expected_frames) {
  // Reference: the Intel float file (first in the list).
  C3dInfo ref_info;
  const MarkerTrajectories ref = ReadC3d((folder / files[0].file).string(), &ref_info);
  EXPECT_EQ(ref.num_markers(), expected_markers);
  EXPECT_EQ(ref.num_frames(), expected_frames);
  EXPECT_DOUBLE_EQ(ref.rate_hz(), 50.0);
  EXPECT_EQ(ref_info.units, "mm");
  EXPECT_GT(ref.CountValid(), 0);
  EXPECT_LT(ref.CountValid(), ref.num_frames() * ref.num_markers()) << "expected some gaps";
  // Integer encodings store each coordinate as a multiple of |POINT:SCALE| (mm). The c3d.org
  // integer files were not all rounded alike: in Sample02 the raw int16 words of dec_int differ
  // from pc_int/sgi_int by one count in 59 coordinates (not a decoding matter: the bytes
  // differ), so an integer file is within one scale step of the float one (plus float rounding).
  const double integer_tolerance_m = ref_info.point_scale * 1e-3 + 1e-7;
  // Float encodings hold the same 32-bit values (VAX F-floating has IEEE's 23 fraction bits).
  const double float_tolerance_m = 1e-12;
  const MarkerTrajectories* intel_int = nullptr;
  std::vector<MarkerTrajectories> all;
  all.reserve(files.size());
  for (const Encoding& e : files) {
    C3dInfo info;
    all.push_back(ReadC3d((folder / e.file).string(), &info));
    const MarkerTrajectories& t = all.back();
    EXPECT_EQ(info.processor, e.processor) << e.file;
    EXPECT_EQ(info.float_data, e.float_data) << e.file;
    EXPECT_EQ(info.point_scale, ref_info.point_scale) << e.file;
    EXPECT_EQ(info.analog_channels, ref_info.analog_channels) << e.file;
    EXPECT_EQ(info.analog_samples_per_frame, ref_info.analog_samples_per_frame) << e.file;
    const double d = CompareTrajectories(ref, t, e.file);
    EXPECT_LE(d, e.float_data ? float_tolerance_m : integer_tolerance_m) << e.file;
    std::cout << folder.filename().string() << "/" << e.file << " (" << t.description
              << "): max |difference| to " << files[0].file << " = " << d << " m" << std::endl;
    if (!e.float_data && e.processor == C3dProcessor::kIntel) intel_int = &t;
    if (!e.float_data && e.processor == C3dProcessor::kMips && intel_int != nullptr) {
      // The same int16 words in the other byte order: identical.
      EXPECT_EQ(CompareTrajectories(*intel_int, t, e.file), 0.0) << e.file;
    }
  }
}

TEST(C3dRealData, Sample01SixEncodingsAgree) {
  MESHSTEER_REQUIRE_SHARED_DATA(folder, "c3d-org-samples/Sample01");
  CheckSixEncodings(folder,
                    {{"Eb015pr.c3d", C3dProcessor::kIntel, true},
                     {"Eb015pi.c3d", C3dProcessor::kIntel, false},
                     {"Eb015sr.c3d", C3dProcessor::kMips, true},
                     {"Eb015si.c3d", C3dProcessor::kMips, false},
                     {"Eb015vr.c3d", C3dProcessor::kDec, true},
                     {"Eb015vi.c3d", C3dProcessor::kDec, false}},
                    26, 450);
  const MarkerTrajectories t = ReadC3d((folder / "Eb015pr.c3d").string());
  EXPECT_EQ(t.name(0), "RFT1");
  EXPECT_EQ(t.name(25), "pv4");  // labels as stored (lower case), trimmed
}

TEST(C3dRealData, Sample02SixEncodingsAgree) {
  MESHSTEER_REQUIRE_SHARED_DATA(folder, "c3d-org-samples/Sample02");
  CheckSixEncodings(folder,
                    {{"pc_real.c3d", C3dProcessor::kIntel, true},
                     {"pc_int.c3d", C3dProcessor::kIntel, false},
                     {"sgi_real.c3d", C3dProcessor::kMips, true},
                     {"sgi_int.c3d", C3dProcessor::kMips, false},
                     {"dec_real.c3d", C3dProcessor::kDec, true},
                     {"dec_int.c3d", C3dProcessor::kDec, false}},
                    36, 89);
  C3dInfo info;
  const MarkerTrajectories t = ReadC3d((folder / "sgi_int.c3d").string(), &info);
  EXPECT_EQ(t.name(0), "RFT1");
  EXPECT_EQ(t.name(35), "LFA3");
  EXPECT_EQ(info.analog_channels, 16);
  EXPECT_EQ(info.analog_samples_per_frame, 4);  // 200 Hz analog / 50 Hz points
  EXPECT_EQ(info.data_start_block, 13);
}

// The shared data's gait-raw.c3d is listed as "DEC integer", but the copy fetched (from
// MoGapFill) is CSV text. If it is a C3D it must read; if not, it must be refused cleanly.
TEST(C3dRealData, GaitRaw) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "c3d-org-samples/gait-raw.c3d");
  const Bytes bytes = meshsteer::testing::ReadFileBytes(path);
  if (bytes.size() >= 512 && bytes[1] == 0x50) {
    C3dInfo info;
    const MarkerTrajectories t = ReadC3d(path.string(), &info);
    EXPECT_EQ(info.processor, C3dProcessor::kDec);
    EXPECT_FALSE(info.float_data);
    EXPECT_GT(t.num_markers(), 0);
    EXPECT_GT(t.CountValid(), 0);
  } else {
    try {
      ReadC3d(path.string());
      FAIL() << "a non-C3D file was accepted";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("gait-raw.c3d: byte 1: not a C3D file"), std::string::npos) << message;
    }
  }
}

// Plausible standing/walking human: every valid marker within 0..2.5 m of the floor (z up).
void CheckHumanHeights(const MarkerTrajectories& t) {
  double min_z = INFINITY;
  double max_z = -INFINITY;
  for (int f = 0; f < t.num_frames(); ++f) {
    for (int m = 0; m < t.num_markers(); ++m) {
      if (!t.valid(f, m)) continue;
      min_z = std::min(min_z, t.position(f, m).z());
      max_z = std::max(max_z, t.position(f, m).z());
    }
  }
  EXPECT_GE(min_z, -0.05);
  EXPECT_LE(max_z, 2.5);
  EXPECT_GT(max_z, 1.2);  // a head
}

TEST(C3dRealData, Hdm05DgLabelsRateAndHeights) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "hdm05-mocap/HDM_dg_06-03_03_120.c3d");
  C3dInfo info;
  const MarkerTrajectories t = ReadC3d(path.string(), &info);
  EXPECT_EQ(t.num_markers(), 44);
  EXPECT_EQ(t.num_frames(), 202);
  EXPECT_DOUBLE_EQ(t.rate_hz(), 120.0);
  EXPECT_EQ(info.processor, C3dProcessor::kIntel);
  EXPECT_TRUE(info.float_data);
  EXPECT_EQ(info.first_frame, 2925);
  EXPECT_DOUBLE_EQ(t.timestamp_s(0), 2924 / 120.0);
  EXPECT_EQ(t.description, "C3D (Intel, float), 44 markers, 120 Hz, units mm");
  EXPECT_EQ(t.name(0), "*0");  // unlabelled points
  for (const char* label : {"Daniel:LFHD", "Daniel:RFHD", "Daniel:C7", "Daniel:CLAV"}) {
    EXPECT_TRUE(t.FindMarker(label).has_value()) << label;
  }
  const int lfhd = *t.FindMarker("Daniel:LFHD");
  EXPECT_GT(t.CountValid(lfhd), 190);
  CheckHumanHeights(t);
  // Head marker about 1.5-1.9 m high.
  for (int f = 0; f < t.num_frames(); ++f) {
    if (!t.valid(f, lfhd)) continue;
    EXPECT_GT(t.position(f, lfhd).z(), 1.4) << f;
    EXPECT_LT(t.position(f, lfhd).z(), 2.0) << f;
  }
}

TEST(C3dRealData, Hdm05MmLabelsRateAndHeights) {
  MESHSTEER_REQUIRE_SHARED_DATA(path, "hdm05-mocap/HDM_mm_01-02_03_120.c3d");
  const MarkerTrajectories t = ReadC3d(path.string());
  EXPECT_EQ(t.num_markers(), 44);
  EXPECT_EQ(t.num_frames(), 3990);
  EXPECT_DOUBLE_EQ(t.rate_hz(), 120.0);
  EXPECT_DOUBLE_EQ(t.timestamp_s(0), 0.0);
  for (const char* label : {"meinard:LFHD", "meinard:RBHD", "meinard:C7", "meinard:T10"}) {
    EXPECT_TRUE(t.FindMarker(label).has_value()) << label;
  }
  CheckHumanHeights(t);
}

// ---------------------------------------------------------------------------------------------
// Writer round trips.

TEST(C3dRoundTrip, ManyMarkersNoiseAndGaps) {
  // 300 markers: labels need POINT:LABELS and LABELS2.
  const MarkerTrajectories t = MakeSynthetic(300, 40, 100.0, 0.25, meshsteer::testing::TestSeed());
  const Bytes bytes = WriteToBytes(t);
  const std::string text(bytes.begin(), bytes.end());
  EXPECT_NE(text.find("LABELS2"), std::string::npos);
  C3dInfo info;
  const MarkerTrajectories back = Parse(bytes, &info);
  EXPECT_EQ(info.processor, C3dProcessor::kIntel);
  EXPECT_TRUE(info.float_data);
  EXPECT_EQ(info.units, "mm");
  EXPECT_EQ(info.first_frame, 26);  // 0.25 s at 100 Hz
  EXPECT_EQ(back.CountValid(), t.CountValid());
  EXPECT_EQ(back.CountValid(1), 0);
  // Float precision: |x| < 2.6 m = 2600 mm, float spacing there 2^-12 mm, i.e. < 2.5e-7 m.
  EXPECT_LE(CompareTrajectories(t, back, "round trip"), 1e-6);
  EXPECT_NEAR(back.timestamp_s(0), 0.25, 1e-12);
}

TEST(C3dRoundTrip, NonRepresentableRateAndOffsetStart) {
  // 59.94 Hz is not a float: kept within float precision. A start between frame times cannot be
  // stored: the file starts at frame 1 (time 0).
  const MarkerTrajectories t = MakeSynthetic(5, 30, 59.94, 0.001, 7);
  const MarkerTrajectories back = Parse(WriteToBytes(t));
  EXPECT_NEAR(back.rate_hz(), 59.94, 59.94 * 1e-7);
  EXPECT_EQ(back.timestamp_s(0), 0.0);
  EXPECT_EQ(back.names(), t.names());
  EXPECT_LE(MaxAbsDifference(t, back), 1e-6);
}

TEST(C3dRoundTrip, MoreFramesThanTheHeaderHolds) {
  const MarkerTrajectories t = MakeSynthetic(1, 70000, 1000.0, 0.0, 3);
  C3dInfo info;
  const MarkerTrajectories back = Parse(WriteToBytes(t), &info);
  EXPECT_EQ(back.num_frames(), 70000);  // POINT:FRAMES stored as a float
  EXPECT_LE(CompareTrajectories(t, back, "70000 frames"), 1e-6);
}

TEST(C3dRoundTrip, EmptyTrajectories) {
  const MarkerTrajectories no_frames({"A", "B"}, 0, 50.0);
  const MarkerTrajectories back = Parse(WriteToBytes(no_frames));
  EXPECT_EQ(back.num_frames(), 0);
  EXPECT_EQ(back.names(), no_frames.names());
  const MarkerTrajectories no_markers({}, 10, 50.0);
  const MarkerTrajectories back2 = Parse(WriteToBytes(no_markers));
  EXPECT_EQ(back2.num_frames(), 10);
  EXPECT_EQ(back2.num_markers(), 0);
}

TEST(C3dRoundTrip, ValidPointAtTheOriginStaysValid) {
  MarkerTrajectories t({"A"}, 2, 10.0);
  t.Set(0, 0, Eigen::Vector3d::Zero());
  const MarkerTrajectories back = Parse(WriteToBytes(t));
  EXPECT_TRUE(back.valid(0, 0));
  EXPECT_FALSE(back.valid(1, 0));
  EXPECT_EQ(back.position(0, 0), Eigen::Vector3d::Zero());
}

TEST(C3dReader, FrameCountAbove32767StoredAsUnsignedInt16) {
  // A 100-frame file grown to 40000 frames, POINT:FRAMES an int16 holding 40000 (0x9c40, which
  // read signed would be -25536): the reader takes int16 counts as unsigned.
  MarkerTrajectories t({"A"}, 100, 100.0);
  for (int f = 0; f < 100; ++f) t.Set(f, 0, Eigen::Vector3d(0.001 * f, 0, 1));
  Bytes b = WriteToBytes(t);
  const std::size_t data_offset = (static_cast<std::size_t>(b[16] | b[17] << 8) - 1) * 512;
  b.resize(data_offset + 100 * 16);
  const float invalid[4] = {0, 0, 0, -1};
  for (int f = 100; f < 40000; ++f) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(invalid);
    b.insert(b.end(), p, p + sizeof(invalid));  // little-endian host assumed (x86, ARM)
  }
  PokeU16(b, 8, 40000);  // header last frame
  PokeU16(b, FindRecord(b, kPointGroup, "FRAMES").data, 40000);
  const MarkerTrajectories back = Parse(b);
  ASSERT_EQ(back.num_frames(), 40000);
  EXPECT_EQ(back.CountValid(), 100);
  EXPECT_NEAR(back.position(99, 0).x(), 0.099, 1e-7);
}

TEST(C3dReader, HeaderRateWhenPointRateIsMissing) {
  MarkerTrajectories t({"A"}, 3, 25.0);
  Bytes b = WriteToBytes(t);
  const Record rate = FindRecord(b, kPointGroup, "RATE");
  b[rate.start + 5] = 'X';  // "RATE" -> "RATX": no POINT:RATE any more
  EXPECT_DOUBLE_EQ(Parse(b).rate_hz(), 25.0);
}

TEST(C3dReader, EmptyAndDuplicateLabelsBecomeUniqueNames) {
  MarkerTrajectories t({"LFHD", "LFHD", "", "M003", " C7 ", "A\tB"}, 1, 10.0);
  const MarkerTrajectories back = Parse(WriteToBytes(t));
  EXPECT_EQ(back.names(),
            (std::vector<std::string>{"LFHD", "LFHD_2", "M003", "M003_2", "C7", "A_B"}));
}

TEST(C3dReader, ManyEqualLabelsAreRenamedQuickly) {
  // 20000 markers all called "A" (no frames): renaming must not be quadratic.
  const MarkerTrajectories t(std::vector<std::string>(20000, "A"), 0, 10.0);
  const MarkerTrajectories back = Parse(WriteToBytes(t));
  ASSERT_EQ(back.num_markers(), 20000);
  EXPECT_EQ(back.name(0), "A");
  EXPECT_EQ(back.name(1), "A_2");
  EXPECT_EQ(back.name(19999), "A_20000");
}

TEST(C3dReader, Units) {
  MarkerTrajectories t({"A"}, 1, 10.0);
  t.Set(0, 0, Eigen::Vector3d(0.1, 0.2, 0.3));
  const Bytes mm = WriteToBytes(t);
  const Record units = FindRecord(mm, kPointGroup, "UNITS");
  const auto with_units = [&](const char* two_chars) {
    Bytes b = mm;
    b[units.data] = static_cast<std::uint8_t>(two_chars[0]);
    b[units.data + 1] = static_cast<std::uint8_t>(two_chars[1]);
    return b;
  };
  C3dInfo info;
  EXPECT_TRUE(Parse(with_units("cm"), &info).position(0, 0).isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_EQ(info.units, "cm");
  EXPECT_TRUE(
      Parse(with_units("m "), &info).position(0, 0).isApprox(Eigen::Vector3d(100, 200, 300)));
  EXPECT_EQ(info.units, "m");
  const MarkerTrajectories unknown = Parse(with_units("xx"), &info);
  EXPECT_TRUE(unknown.position(0, 0).isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  EXPECT_TRUE(info.units_assumed);
  EXPECT_NE(unknown.description.find("'xx' unknown (assumed mm)"), std::string::npos)
      << unknown.description;
}

// ---------------------------------------------------------------------------------------------
// Bad input.

TEST(C3dBadInput, BrokenVariantsOfRealFilesThrowOnlyInputError) {
  MESHSTEER_REQUIRE_SHARED_DATA(root, "c3d-org-samples");
  std::vector<std::filesystem::path> files;
  for (const char* f :
       {"Sample01/Eb015pi.c3d", "Sample01/Eb015pr.c3d", "Sample01/Eb015si.c3d",
        "Sample01/Eb015sr.c3d", "Sample01/Eb015vi.c3d", "Sample01/Eb015vr.c3d",
        "Sample02/dec_int.c3d", "Sample02/dec_real.c3d", "Sample02/pc_int.c3d",
        "Sample02/pc_real.c3d", "Sample02/sgi_int.c3d", "Sample02/sgi_real.c3d", "gait-raw.c3d"}) {
    files.push_back(root / f);
  }
  // The small HDM05 take (the 2.7 MB one would need 300 copies in memory at once).
  const auto hdm = meshsteer::testing::SharedDataPath("hdm05-mocap/HDM_dg_06-03_03_120.c3d");
  if (!hdm.empty()) files.push_back(hdm);
  int parsed = 0;
  int refused = 0;
  for (const auto& file : files) {
    const Bytes valid = meshsteer::testing::ReadFileBytes(file);
    for (const auto& variant :
         meshsteer::testing::MakeBrokenVariants(valid, 300, meshsteer::testing::TestSeed())) {
      try {
        Parse(variant.bytes);
        ++parsed;
      } catch (const InputError& e) {
        ++refused;
        EXPECT_EQ(std::string(e.what()).rfind("test.c3d: ", 0), 0u) << e.what();
      } catch (const std::exception& e) {
        ADD_FAILURE() << file << ", " << variant.label << ": not an InputError: " << e.what();
      }
    }
  }
  std::cout << "broken variants: " << parsed << " parsed, " << refused << " refused" << std::endl;
  EXPECT_GT(refused, 0);
}

TEST(C3dBadInput, BrokenVariantsOfAWrittenFile) {
  const Bytes valid = WriteToBytes(MakeSynthetic(260, 5, 30.0, 0.0, 11));
  for (const auto& variant : meshsteer::testing::MakeBrokenVariants(valid, 300, 5)) {
    try {
      Parse(variant.bytes);
    } catch (const InputError&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << variant.label << ": not an InputError: " << e.what();
    }
  }
}

class C3dHostile : public ::testing::Test {
 protected:
  void SetUp() override { valid_ = WriteToBytes(MakeSynthetic(4, 10, 50.0, 0.0, 1)); }
  Bytes valid_;
};

TEST_F(C3dHostile, HugePointCount) {
  Bytes b = valid_;
  PokeU16(b, 2, 65535);  // header only: disagrees with POINT:USED
  std::string message = ParseErrorMessage(b);
  EXPECT_NE(message.find("test.c3d: byte 2: "), std::string::npos) << message;
  // Header and POINT:USED both: the frames cannot fit in the file.
  PokeU16(b, FindRecord(b, kPointGroup, "USED").data, 65535);
  message = ParseErrorMessage(b);
  const std::size_t data_offset = (static_cast<std::size_t>(b[16] | b[17] << 8) - 1) * 512;
  EXPECT_NE(message.find("byte " + std::to_string(data_offset) + ": frame 1 of 10"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("extends past the end of the file"), std::string::npos) << message;
}

TEST_F(C3dHostile, ParameterPointerBackwards) {
  Bytes b = valid_;
  const Record rate = FindRecord(b, kPointGroup, "RATE");
  // Points back at its own record: an endless loop for a naive reader.
  PokeU16(b, rate.pointer,
          static_cast<unsigned>(-static_cast<int>(rate.pointer - rate.start)) & 0xffff);
  const std::string message = ParseErrorMessage(b);
  EXPECT_NE(message.find("byte " + std::to_string(rate.pointer) + ": "), std::string::npos)
      << message;
  EXPECT_NE(message.find("backwards"), std::string::npos) << message;
}

TEST_F(C3dHostile, DataStartBeyondEndOfFile) {
  Bytes b = valid_;
  PokeU16(b, 16, 60000);
  PokeU16(b, FindRecord(b, kPointGroup, "DATA_START").data, 60000);
  const std::string message = ParseErrorMessage(b);
  EXPECT_NE(message.find("test.c3d: byte 16: the data section starts at byte 30719488"),
            std::string::npos)
      << message;
}

TEST_F(C3dHostile, LabelsPastTheEndOfTheFile) {
  Bytes b = valid_;
  const Record labels = FindRecord(b, kPointGroup, "LABELS");
  b.resize(labels.data + 3);  // cut inside the label data
  const std::string message = ParseErrorMessage(b);
  EXPECT_NE(message.find("test.c3d: byte " + std::to_string(labels.data) +
                         ": parameter POINT:LABELS extends past the end of the file"),
            std::string::npos)
      << message;
}

TEST_F(C3dHostile, HugeLabelDimensions) {
  Bytes b = valid_;
  const Record labels = FindRecord(b, kPointGroup, "LABELS");
  // Dimensions 255 x 255 (x 255 ... ) claimed by a small file: refused before allocating.
  b[labels.pointer + 3] = 7;
  for (int d = 0; d < 7; ++d) b[labels.pointer + 4 + d] = 255;
  EXPECT_NE(ParseErrorMessage(b).find("parameter POINT:LABELS extends past the end"),
            std::string::npos);
}

TEST_F(C3dHostile, OtherHeaderDamage) {
  Bytes b = valid_;
  b[1] = 0x51;
  EXPECT_NE(ParseErrorMessage(b).find("byte 1: not a C3D file"), std::string::npos);
  b = valid_;
  b[512 + 3] = 99;
  EXPECT_NE(ParseErrorMessage(b).find("byte 515: unknown processor type 99"), std::string::npos);
  b = valid_;
  b[0] = 200;
  EXPECT_NE(ParseErrorMessage(b).find("byte 101888: parameter section header (block 200) "
                                      "extends past the end"),
            std::string::npos);
  b = valid_;
  PokeU16(b, 4, 3);  // analog values disagree with ANALOG:USED = 0
  EXPECT_NE(ParseErrorMessage(b).find("byte 4: "), std::string::npos);
  b = valid_;
  b.resize(b.size() - 512);  // the last frames are missing
  EXPECT_NE(ParseErrorMessage(b).find("extends past the end of the file"), std::string::npos);
  EXPECT_NE(ParseErrorMessage(Bytes(100, 0)).find("byte 100: the file ends inside the"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Write failures leave no file.

TEST(C3dWriter, NonUniformTimestampsThrowAndLeaveNoFile) {
  MarkerTrajectories t({"A"}, 3, 0.0);
  t.SetTimestamps({0.0, 0.1, 0.3});
  ASSERT_EQ(t.rate_hz(), 0.0);
  meshsteer::testing::TempDir dir;
  const std::filesystem::path path = dir / "out.c3d";
  EXPECT_THROW(WriteC3d(path.string(), t), InputError);
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(C3dWriter, OverlongNameThrowsAndLeavesNoFile) {
  MarkerTrajectories t({std::string(300, 'x')}, 1, 10.0);
  meshsteer::testing::TempDir dir;
  const std::filesystem::path path = dir / "out.c3d";
  EXPECT_THROW(WriteC3d(path.string(), t), InputError);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(C3dWriter, UnwritableFolderThrowsInputError) {
  MarkerTrajectories t({"A"}, 1, 10.0);
  EXPECT_THROW(WriteC3d("/nonexistent-folder/out.c3d", t), InputError);
}

}  // namespace
}  // namespace meshsteer
