// Frame sources on generated files: every frame back in order, natural name order in folders,
// truncated videos stop with a message after the readable frames, clear errors otherwise.
#include "vision/capture/frame_source.h"

#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer::capture {
namespace {

namespace fs = std::filesystem;

// Frame k is uniformly grey with level 20 + 10 (k mod 20) (survives MJPEG nearly exactly).
int LevelOf(int k) { return 20 + 10 * (k % 20); }
cv::Mat Grey(int k, int w = 64, int h = 48) { return cv::Mat(h, w, CV_8UC3, cv::Scalar::all(LevelOf(k))); }

std::string WriteVideo(const fs::path& path, int frames) {
  cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(64, 48));
  EXPECT_TRUE(writer.isOpened());
  for (int k = 0; k < frames; ++k) writer.write(Grey(k));
  writer.release();
  return path.string();
}

int Level(const Frame& f) { return f.pixels[(f.height / 2 * f.width + f.width / 2) * 3]; }

TEST(FrameSource, VideoFileGivesEveryFrameInOrder) {
  testing::TempDir dir;
  const std::string path = WriteVideo(dir / "v.avi", 12);
  auto source = OpenFrameSource(path);
  EXPECT_EQ(source->width(), 64);
  EXPECT_EQ(source->height(), 48);
  EXPECT_NEAR(source->rate_hz(), 25.0, 1e-6);
  EXPECT_EQ(source->frame_count(), 12);
  Frame f;
  int n = 0;
  while (source->Next(&f)) {
    EXPECT_EQ(f.index, n);
    EXPECT_NEAR(f.timestamp_s, n / 25.0, 1e-9);
    EXPECT_NEAR(Level(f), LevelOf(n), 2) << n;
    EXPECT_FALSE(f.view().Check().size());
    ++n;
  }
  EXPECT_EQ(n, 12);
  EXPECT_TRUE(source->end_message().empty()) << source->end_message();
}

TEST(FrameSource, TruncatedVideoStopsWithAMessageAfterTheReadableFrames) {
  testing::TempDir dir;
  // 300 small frames: the AVI header is a small part of the file, so its first half holds
  // about 150 frames.
  const std::string path = WriteVideo(dir / "v.avi", 300);
  auto bytes = testing::ReadFileBytes(path);
  bytes.resize(bytes.size() / 2);
  testing::WriteFileBytes(dir / "half.avi", bytes);
  std::unique_ptr<FrameSource> source;
  try {
    source = OpenFrameSource((dir / "half.avi").string());
  } catch (const InputError& e) {
    // Some FFmpeg builds refuse a file without its index: also a clear error naming the file.
    EXPECT_NE(std::string(e.what()).find("half.avi"), std::string::npos) << e.what();
    return;
  }
  Frame f;
  int n = 0;
  while (source->Next(&f)) {
    EXPECT_NEAR(Level(f), LevelOf(n), 2) << n;
    ++n;
  }
  EXPECT_GT(n, 100);  // the first half was read
  EXPECT_LT(n, 300);
  if (source->frame_count() == 300) {
    EXPECT_NE(source->end_message().find("truncated or corrupt"), std::string::npos) << source->end_message();
  }
}

TEST(FrameSource, ImageFolderInNaturalOrder) {
  testing::TempDir dir;
  fs::create_directories(dir / "f");
  for (int k : {1, 2, 10, 3}) cv::imwrite((dir / "f" / ("img" + std::to_string(k) + ".png")).string(), Grey(k));
  std::ofstream(dir / "f" / "notes.txt") << "ignored";
  auto source = OpenFrameSource((dir / "f").string());
  EXPECT_EQ(source->frame_count(), 4);
  Frame f;
  std::vector<int> levels;
  std::vector<std::string> names;
  while (source->Next(&f)) {
    levels.push_back(Level(f));
    names.push_back(fs::path(f.path).filename().string());
  }
  EXPECT_EQ(names, (std::vector<std::string>{"img1.png", "img2.png", "img3.png", "img10.png"}));
  EXPECT_EQ(levels, (std::vector<int>{LevelOf(1), LevelOf(2), LevelOf(3), LevelOf(10)}));  // img1 img2 img3 img10
  // A single image is a one-frame source.
  auto one = OpenFrameSource((dir / "f" / "img3.png").string());
  ASSERT_TRUE(one->Next(&f));
  EXPECT_EQ(Level(f), LevelOf(3));
  EXPECT_FALSE(one->Next(&f));
}

TEST(FrameSource, BadInputsAreClearErrors) {
  testing::TempDir dir;
  EXPECT_INPUT_ERROR(OpenFrameSource((dir / "missing.avi").string()), "no such file");
  fs::create_directories(dir / "empty");
  EXPECT_INPUT_ERROR(OpenFrameSource((dir / "empty").string()), "no images");
  std::ofstream(dir / "junk.avi") << "this is not a video at all";
  EXPECT_THROW(OpenFrameSource((dir / "junk.avi").string()), InputError);
  std::ofstream(dir / "junk.png") << "not a png";
  EXPECT_INPUT_ERROR(OpenFrameSource((dir / "junk.png").string()), "cannot read the image");
  // Images of different sizes in one folder.
  fs::create_directories(dir / "mixed");
  cv::imwrite((dir / "mixed" / "a1.png").string(), Grey(1));
  cv::imwrite((dir / "mixed" / "a2.png").string(), Grey(2, 32, 32));
  auto source = OpenFrameSource((dir / "mixed").string());
  Frame f;
  EXPECT_TRUE(source->Next(&f));
  EXPECT_INPUT_ERROR(source->Next(&f), "differs");
}

}  // namespace
}  // namespace meshsteer::capture
