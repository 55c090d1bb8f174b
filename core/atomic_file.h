// Output files that appear whole or not at all. A writer writes into a temporary sibling
// ("<name>.partial-<random>") and Commit() renames it onto the final name; if the writer throws
// before Commit(), the destructor removes the temporary, so no partial output is left behind.
#ifndef MESHSTEER_CORE_ATOMIC_FILE_H_
#define MESHSTEER_CORE_ATOMIC_FILE_H_

#include <filesystem>
#include <fstream>
#include <string>

namespace meshsteer {

class AtomicOutputFile {
 public:
  // Opens the temporary file (binary). Throws InputError if the folder is not writable.
  explicit AtomicOutputFile(const std::filesystem::path& path);
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  std::ofstream& stream() { return stream_; }
  // Flushes, checks for write errors (InputError naming the file) and renames into place.
  void Commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path temp_path_;
  std::ofstream stream_;
  bool committed_ = false;
};

// The same for an output folder (e.g. an OBJ frame sequence). Files are written into
// temp_path(); Commit() replaces `path` (which must not exist, or be an empty folder, or be a
// folder this program wrote before, i.e. one holding only files of the same sequence kind:
// the caller decides with `allow_replace`).
class AtomicOutputDir {
 public:
  AtomicOutputDir(const std::filesystem::path& path, bool allow_replace);
  ~AtomicOutputDir();
  AtomicOutputDir(const AtomicOutputDir&) = delete;
  AtomicOutputDir& operator=(const AtomicOutputDir&) = delete;

  const std::filesystem::path& temp_path() const { return temp_path_; }
  void Commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path temp_path_;
  bool allow_replace_ = false;
  bool committed_ = false;
};

// Temporary sibling name for `path` (not created).
std::filesystem::path TemporarySibling(const std::filesystem::path& path);

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_ATOMIC_FILE_H_
