// The AVI writer: what it writes reads back through OpenFrameSource (FFmpeg) frame by frame,
// after Close() and also as it is mid-recording (a copy taken without Close(), as after SIGKILL).
#include "vision/capture/avi_writer.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "tests/testing/testing.h"
#include "vision/capture/emulated_v4l2.h"
#include "vision/capture/frame_source.h"

namespace meshsteer::capture {
namespace {

namespace fs = std::filesystem;

// Largest difference between a decoded frame and the emulator's MJPEG cell pattern.
int MjpegError(const Frame& frame, std::uint32_t sequence) {
  int worst = 0;
  for (int y = 8; y < frame.height; y += 16)
    for (int x = 8; x < frame.width; x += 16) {
      std::uint8_t bgr[3];
      EmulatedCellBgr(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y), sequence, bgr);
      const std::uint8_t* p = &frame.pixels[(static_cast<std::size_t>(y) * frame.width + x) * 3];
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(p[c] - bgr[c]));
    }
  return worst;
}

TEST(AviWriter, MjpegPassesThroughAndReadsBackBeforeAndAfterClose) {
  testing::TempDir dir;
  const fs::path path = dir / "cam0.avi", cut = dir / "cut.avi", half = dir / "half.avi";
  AviWriterOptions o;
  o.width = 160;
  o.height = 96;
  o.rate_numerator = 25;
  {
    AviWriter writer(path.string(), o);
    for (std::uint32_t k = 0; k < 9; ++k) {
      const auto jpeg = EmulatedJpeg(160, 96, k, 90);
      ASSERT_EQ(writer.WriteFrame(jpeg.data(), jpeg.size()), "");
      if (k == 5) fs::copy_file(path, cut);  // the file as a kill after frame 6 leaves it
      if (k == 7) fs::copy_file(path, half);
    }
    EXPECT_EQ(writer.frames(), 9);
    // A kill in the middle of writing frame 9: the file after frame 8 plus the start of frame 9's
    // chunk, still under the 'JUNK' name the writer gives a chunk until all of it is written.
    auto bytes = testing::ReadFileBytes(half);
    const auto all = testing::ReadFileBytes(path);
    const std::size_t chunk = bytes.size();
    bytes.insert(bytes.end(), all.begin() + chunk, all.begin() + chunk + 8 + 200);
    ASSERT_EQ(std::string(bytes.begin() + chunk, bytes.begin() + chunk + 4), "00dc");
    std::copy_n("JUNK", 4, bytes.begin() + chunk);
    testing::WriteFileBytes(half, bytes);
    EXPECT_EQ(writer.Close(), "");
  }
  for (const auto& [file, frames] : {std::pair<fs::path, int>{path, 9}, {cut, 6}, {half, 8}}) {
    auto source = OpenFrameSource(file.string());
    EXPECT_EQ(source->width(), 160);
    EXPECT_EQ(source->height(), 96);
    EXPECT_NEAR(source->rate_hz(), 25.0, 1e-9);
    Frame frame;
    int n = 0;
    while (source->Next(&frame)) {
      EXPECT_LE(MjpegError(frame, static_cast<std::uint32_t>(n)), 12) << file << " frame " << n;
      ++n;
    }
    EXPECT_EQ(n, frames) << file;
    EXPECT_EQ(source->end_message(), "") << file;
  }
}

TEST(AviWriter, RawYuy2ReadsBackAsTheLuma) {
  testing::TempDir dir;
  const fs::path path = dir / "cam0.avi";
  AviWriterOptions o;
  o.width = 64;
  o.height = 32;
  o.codec = "YUY2";
  {
    AviWriter writer(path.string(), o);
    for (std::uint32_t k = 0; k < 4; ++k) {
      const auto yuyv = EmulatedYuyv(64, 32, k);
      ASSERT_EQ(writer.WriteFrame(yuyv.data(), yuyv.size()), "");
    }
  }  // closed by the destructor
  auto source = OpenFrameSource(path.string());
  Frame frame;
  for (std::uint32_t k = 0; k < 4; ++k) {
    ASSERT_TRUE(source->Next(&frame)) << source->end_message();
    int worst = 0;
    for (std::uint32_t y = 0; y < 32; ++y)
      for (std::uint32_t x = 0; x < 64; ++x) {
        // FFmpeg's YUYV to BGR: video range BT.601, grey = 1.164 (Y - 16).
        const int want =
            std::clamp(static_cast<int>(std::lround(1.164 * (EmulatedLuma(x, y, k) - 16))), 0, 255);
        worst = std::max(worst, std::abs(frame.pixels[(y * 64 + x) * 3 + 1] - want));
      }
    EXPECT_LE(worst, 3) << "frame " << k;
  }
  EXPECT_FALSE(source->Next(&frame));
}

TEST(AviWriter, RefusesBadOptionsAndUnwritablePaths) {
  AviWriterOptions o;
  EXPECT_THROW(AviWriter("/nonexistent/dir/x.avi", o), InputError);  // empty size
  o.width = o.height = 16;
  EXPECT_THROW(AviWriter("/nonexistent/dir/x.avi", o), InputError);
  o.codec = "H264";
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace meshsteer::capture
