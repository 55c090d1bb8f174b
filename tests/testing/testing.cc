#include "tests/testing/testing.h"

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <random>
#include <stdexcept>
#include <system_error>

namespace meshsteer::testing {

std::filesystem::path SharedDataDir() { return MESHSTEER_SHARED_DATA_DIR; }

std::filesystem::path SharedDataPath(const std::string& relative) {
  const std::filesystem::path p = SharedDataDir() / relative;
  std::error_code ec;
  return std::filesystem::exists(p, ec) ? p : std::filesystem::path();
}

std::uint32_t TestSeed() {
  const char* s = std::getenv("MESHSTEER_TEST_SEED");
  return s ? static_cast<std::uint32_t>(std::strtoul(s, nullptr, 10)) : 42u;
}

TempDir::TempDir() {
  std::random_device rd;
  const auto base = std::filesystem::temp_directory_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    const auto p = base / ("meshsteer_test_" + std::to_string(rd()));
    if (std::filesystem::create_directory(p)) {
      path_ = p;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary folder");
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::vector<std::uint8_t> ReadFileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

void WriteFileBytes(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::vector<BrokenFile> MakeBrokenVariants(const std::vector<std::uint8_t>& valid,
                                           int num_mutations, std::uint32_t seed) {
  std::vector<BrokenFile> out;
  const std::size_t n = valid.size();
  for (std::size_t len : {std::size_t{0}, std::size_t{1}, std::size_t{7}, n / 16, n / 4, n / 2,
                          n - n / 8, n > 0 ? n - 1 : 0}) {
    if (len >= n) continue;
    out.push_back({"truncated to " + std::to_string(len) + " bytes",
                   std::vector<std::uint8_t>(valid.begin(), valid.begin() + len)});
  }
  if (n == 0) return out;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> pos(0, n - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  const std::uint8_t specials[] = {0x00, 0xff, 0x7f, 0x80, '-', '9', ',', '\n', 'n'};
  for (int i = 0; i < num_mutations; ++i) {
    std::vector<std::uint8_t> b = valid;
    // Mutations cluster in the first kilobyte too, where headers live.
    const int edits = 1 + i % 4;
    std::string label = "mutation " + std::to_string(i) + " at";
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = (i % 2 == 0) ? pos(rng) % std::min<std::size_t>(n, 1024) : pos(rng);
      b[at] = (i % 3 == 0) ? specials[byte(rng) % sizeof(specials)]
                           : static_cast<std::uint8_t>(byte(rng));
      label += " " + std::to_string(at);
    }
    out.push_back({label, std::move(b)});
  }
  return out;
}

ProgramResult RunProgram(const std::filesystem::path& dir, const std::string& command_line) {
  const std::filesystem::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string cmd = command_line + " >'" + out.string() + "' 2>'" + err.string() + "'";
  const int raw = std::system(cmd.c_str());
  ProgramResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = ReadTextFile(out);
  r.err = ReadTextFile(err);
  return r;
}

std::string ReadTextFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

std::map<std::string, std::string> SnapshotFolder(const std::filesystem::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root))
    if (e.is_regular_file())
      files[std::filesystem::relative(e.path(), root).string()] = ReadTextFile(e.path());
  return files;
}

int CountLines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

}  // namespace meshsteer::testing
