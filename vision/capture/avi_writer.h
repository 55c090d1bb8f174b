// A Motion-JPEG (or raw YUY2) AVI writer that keeps the file readable at every moment (issue 6,
// `meshsteer record`): each frame is appended as one chunk, written as 'JUNK' (skipped by readers)
// and renamed '00dc' once all of it is written; the header's frame count and sizes are updated
// right after, so a recording cut short by an unplug, a crash or SIGKILL
// is a valid AVI of the frames written so far (FFmpeg reads it without the index). Close() adds
// the idx1 index. Payloads are written as they are (MJPEG passes through, no re-encoding).
//
// Limit: AVI 1.0 sizes are 32-bit; WriteFrame refuses to grow a file past 4 GB - 64 MB and
// says so (OpenDML is not written).
#ifndef MESHSTEER_VISION_CAPTURE_AVI_WRITER_H_
#define MESHSTEER_VISION_CAPTURE_AVI_WRITER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace meshsteer::capture {

struct AviWriterOptions {
  std::uint32_t width = 0, height = 0;
  std::string codec = "MJPG";  // "MJPG" (JPEG payloads) or "YUY2" (raw YUYV, width * 2 bytes a row)
  std::uint32_t rate_numerator = 30, rate_denominator = 1;  // frames per second = num / den
  void Check() const;  // InputError for an empty size, unknown codec or zero rate
};

class AviWriter {
 public:
  // Creates (truncates) `path`; InputError naming it if it cannot be created.
  AviWriter(const std::string& path, const AviWriterOptions& options);
  ~AviWriter();  // Close()s, ignoring errors
  AviWriter(const AviWriter&) = delete;
  AviWriter& operator=(const AviWriter&) = delete;

  // Appends one frame; returns "" or why it could not (disk full, size limit): the file stays
  // readable up to the previous frame either way.
  std::string WriteFrame(const std::uint8_t* data, std::size_t size);
  // Writes the index and final sizes; returns "" or the error.
  std::string Close();
  std::int64_t frames() const { return frames_; }
  std::uint64_t bytes() const { return end_; }
  const std::string& path() const { return path_; }

 private:
  std::string PatchHeader();
  std::string path_;
  AviWriterOptions options_;
  int fd_ = -1;
  std::uint64_t end_ = 0;  // file size
  std::int64_t frames_ = 0;
  std::uint32_t max_chunk_ = 0;
  std::vector<std::uint8_t> index_;  // idx1 entries, 16 bytes a frame
  bool closed_ = false;
};

}  // namespace meshsteer::capture

#endif  // MESHSTEER_VISION_CAPTURE_AVI_WRITER_H_
