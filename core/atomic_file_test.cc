#include "core/atomic_file.h"

#include <gtest/gtest.h>

#include <fstream>
#include <stdexcept>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

int CountEntries(const fs::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(AtomicOutputFile, AppearsOnlyOnCommit) {
  testing::TempDir dir;
  const fs::path p = dir / "out.txt";
  {
    AtomicOutputFile f(p);
    f.stream() << "hello";
    EXPECT_FALSE(fs::exists(p));
    f.Commit();
  }
  std::ifstream in(p);
  std::string s;
  in >> s;
  EXPECT_EQ(s, "hello");
  EXPECT_EQ(CountEntries(dir.path()), 1);
}

TEST(AtomicOutputFile, LeavesNothingWhenTheWriterThrows) {
  testing::TempDir dir;
  const fs::path p = dir / "out.txt";
  try {
    AtomicOutputFile f(p);
    f.stream() << "partial";
    throw std::runtime_error("writer failed");
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(fs::exists(p));
  EXPECT_EQ(CountEntries(dir.path()), 0);
}

TEST(AtomicOutputFile, UnwritableFolderIsAnInputError) {
  EXPECT_THROW(AtomicOutputFile("/nonexistent-folder/x/out.txt"), InputError);
}

TEST(AtomicOutputDir, ReplacesOnlyOnCommitAndRefusesForeignFolders) {
  testing::TempDir dir;
  const fs::path out = dir / "seq";
  {
    AtomicOutputDir d(out, false);
    std::ofstream(d.temp_path() / "000001.obj") << "v 0 0 0\n";
    EXPECT_FALSE(fs::exists(out));
    d.Commit();
  }
  EXPECT_TRUE(fs::exists(out / "000001.obj"));
  EXPECT_THROW(AtomicOutputDir(out, false), InputError);  // not empty, no replace
  {
    AtomicOutputDir d(out, true);
    std::ofstream(d.temp_path() / "000002.obj") << "v 0 0 0\n";
    // destroyed without Commit: the old folder stays as it was
  }
  EXPECT_TRUE(fs::exists(out / "000001.obj"));
  EXPECT_FALSE(fs::exists(out / "000002.obj"));
  EXPECT_EQ(CountEntries(dir.path()), 1);
}

}  // namespace
}  // namespace meshsteer
