// Shared test support: data paths, temporary folders, skip-when-absent for real data.
#ifndef MESHSTEER_TESTS_TESTING_TESTING_H_
#define MESHSTEER_TESTS_TESTING_TESTING_H_

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"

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

// A program run through the shell: exit status (-1 if it did not exit normally) and what it
// printed. RunProgram writes stdout/stderr into `dir` (stdout.txt, stderr.txt) and reads them
// back; `command_line` is passed to the shell as it is (quote paths with '...').
struct ProgramResult {
  int status = -1;
  std::string out, err;
};
ProgramResult RunProgram(const std::filesystem::path& dir, const std::string& command_line);
// A whole text file ("" if it cannot be read).
std::string ReadTextFile(const std::filesystem::path& path);
// Number of newline characters.
int CountLines(const std::string& text);
// Relative path -> bytes of every file under `root` (for byte-identical output checks).
std::map<std::string, std::string> SnapshotFolder(const std::filesystem::path& root);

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

// The message of the meshsteer::InputError that `fn` throws; "" and a test failure if it
// throws none (any other exception escapes and fails the test).
template <typename Fn>
std::string InputErrorMessage(Fn&& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

// Statistics of 2D errors (pixels): count, max and mean length, mean vector (bias).
struct PixelErrorStats {
  int n = 0;
  double max = 0, sum = 0;
  Eigen::Vector2d signed_sum = Eigen::Vector2d::Zero();
  void Add(const Eigen::Vector2d& e) {
    ++n;
    max = std::max(max, e.norm());
    sum += e.norm();
    signed_sum += e;
  }
  double mean() const { return n ? sum / n : 0.0; }
  Eigen::Vector2d bias() const {
    return n ? Eigen::Vector2d(signed_sum / n) : Eigen::Vector2d::Zero();
  }
  std::string Text() const {
    char b[160];
    std::snprintf(b, sizeof(b), "n %d, max %.4f px, mean %.4f px, bias (%.4f, %.4f) px", n, max,
                  mean(), bias().x(), bias().y());
    return b;
  }
};

}  // namespace meshsteer::testing

// Expects `statement` to throw an InputError whose message contains `substring`.
#define EXPECT_INPUT_ERROR(statement, substring)                                          \
  do {                                                                                    \
    const std::string message_ =                                                          \
        ::meshsteer::testing::InputErrorMessage([&] { (void)(statement); });              \
    EXPECT_NE(message_.find(substring), std::string::npos)                                \
        << "message: '" << message_ << "' lacks '" << (substring) << "'";                 \
  } while (0)

// Skips the current test with a clear message when the real-data path is absent. Assigns the
// full path to `var`.
#define MESHSTEER_REQUIRE_SHARED_DATA(var, relative)                                      \
  const std::filesystem::path var = ::meshsteer::testing::SharedDataPath(relative);       \
  if (var.empty()) {                                                                      \
    GTEST_SKIP() << "real data '" << (relative) << "' not found under "                   \
                 << ::meshsteer::testing::SharedDataDir() << " (it ships only in shared/)"; \
  }

#endif  // MESHSTEER_TESTS_TESTING_TESTING_H_
