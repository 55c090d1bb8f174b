#include "core/atomic_file.h"

#include <random>
#include <system_error>

#include "core/error.h"

namespace meshsteer {

std::filesystem::path TemporarySibling(const std::filesystem::path& path) {
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  std::filesystem::path p = path;
  p += ".partial-" + std::to_string(rng() % 1000000000ull);
  return p;
}

AtomicOutputFile::AtomicOutputFile(const std::filesystem::path& path)
    : path_(path), temp_path_(TemporarySibling(path)) {
  stream_.open(temp_path_, std::ios::binary | std::ios::trunc);
  if (!stream_) ThrowInputError(path.string(), "", "cannot open for writing");
}

AtomicOutputFile::~AtomicOutputFile() {
  if (!committed_) {
    stream_.close();
    std::error_code ec;
    std::filesystem::remove(temp_path_, ec);
  }
}

void AtomicOutputFile::Commit() {
  stream_.flush();
  const bool ok = static_cast<bool>(stream_);
  stream_.close();
  if (!ok || stream_.fail()) ThrowInputError(path_.string(), "", "write failed (disk full?)");
  std::error_code ec;
  std::filesystem::rename(temp_path_, path_, ec);
  if (ec) ThrowInputError(path_.string(), "", "cannot move output into place: " + ec.message());
  committed_ = true;
}

AtomicOutputDir::AtomicOutputDir(const std::filesystem::path& path, bool allow_replace)
    : path_(path), temp_path_(TemporarySibling(path)), allow_replace_(allow_replace) {
  std::error_code ec;
  if (std::filesystem::exists(path_, ec)) {
    if (!std::filesystem::is_directory(path_, ec)) {
      ThrowInputError(path_.string(), "", "exists and is not a folder");
    }
    if (!allow_replace_ && !std::filesystem::is_empty(path_, ec)) {
      ThrowInputError(path_.string(), "", "folder exists and is not empty (not overwriting)");
    }
  }
  std::filesystem::create_directories(temp_path_, ec);
  if (ec) ThrowInputError(path_.string(), "", "cannot create output folder: " + ec.message());
}

AtomicOutputDir::~AtomicOutputDir() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove_all(temp_path_, ec);
  }
}

void AtomicOutputDir::Commit() {
  std::error_code ec;
  if (std::filesystem::exists(path_, ec)) std::filesystem::remove_all(path_, ec);
  if (ec) ThrowInputError(path_.string(), "", "cannot replace folder: " + ec.message());
  std::filesystem::rename(temp_path_, path_, ec);
  if (ec) ThrowInputError(path_.string(), "", "cannot move output into place: " + ec.message());
  committed_ = true;
}

}  // namespace meshsteer
