// Shared test support: data paths, temporary folders, skip-when-absent for real data.
#ifndef MESHSTEER_TESTS_TESTING_TESTING_H_
#define MESHSTEER_TESTS_TESTING_TESTING_H_

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace meshsteer::testing {

// Folder of real third-party data (../shared/data from the source tree, fixed at compile
// time). May not exist: a user's fresh clone has no shared/.
std::filesystem::path SharedDataDir();

// SharedDataDir() / relative if that file or folder exists, else an empty path.
std::filesystem::path SharedDataPath(const std::string& relative);

// The seed of this test run (MESHSTEER_TEST_SEED environment variable, default 42), printed
// by the test main so that a failure can be replayed.
std::uint32_t TestSeed();

// A fresh, empty folder under the system temp folder, removed with its contents on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

std::vector<std::uint8_t> ReadFileBytes(const std::filesystem::path& path);
void WriteFileBytes(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);

// Broken variants of a valid file for bad-input tests: truncations at several lengths and
// deterministic byte mutations (seeded). Each entry: a short label + the bytes.
struct BrokenFile {
  std::string label;
  std::vector<std::uint8_t> bytes;
};
std::vector<BrokenFile> MakeBrokenVariants(const std::vector<std::uint8_t>& valid,
                                           int num_mutations, std::uint32_t seed);

}  // namespace meshsteer::testing

// Skips the current test with a clear message when the real-data path is absent. Assigns the
// full path to `var`.
#define MESHSTEER_REQUIRE_SHARED_DATA(var, relative)                                      \
  const std::filesystem::path var = ::meshsteer::testing::SharedDataPath(relative);       \
  if (var.empty()) {                                                                      \
    GTEST_SKIP() << "real data '" << (relative) << "' not found under "                   \
                 << ::meshsteer::testing::SharedDataDir() << " (it ships only in shared/)"; \
  }

#endif  // MESHSTEER_TESTS_TESTING_TESTING_H_
