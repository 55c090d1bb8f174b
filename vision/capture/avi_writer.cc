#include "vision/capture/avi_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/error.h"

namespace meshsteer::capture {
namespace {

// Byte layout of the header this writer makes (all little-endian).
constexpr std::uint32_t kRiffSize = 4, kAvihTotalFrames = 48, kAvihBuffer = 60, kAvihFlags = 44;
constexpr std::uint32_t kStrhLength = 140, kStrhBuffer = 144, kMoviSize = 216, kMoviFourcc = 220;
constexpr std::uint32_t kHeaderEnd = 224;
constexpr std::uint64_t kMaxFile = (1ull << 32) - (64ull << 20);

void Put16(std::vector<std::uint8_t>* b, std::uint16_t v) {
  b->push_back(static_cast<std::uint8_t>(v));
  b->push_back(static_cast<std::uint8_t>(v >> 8));
}
void Put32(std::vector<std::uint8_t>* b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b->push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void PutTag(std::vector<std::uint8_t>* b, const char* tag) { b->insert(b->end(), tag, tag + 4); }

std::string WriteAll(int fd, const std::uint8_t* data, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, data, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return std::strerror(errno);
    }
    data += w;
    n -= static_cast<std::size_t>(w);
  }
  return "";
}

std::string PWrite32(int fd, std::uint32_t offset, std::uint32_t v) {
  std::uint8_t b[4];
  for (int i = 0; i < 4; ++i) b[i] = static_cast<std::uint8_t>(v >> (8 * i));
  for (;;) {
    const ssize_t w = ::pwrite(fd, b, 4, offset);
    if (w == 4) return "";
    if (w < 0 && errno == EINTR) continue;
    return w < 0 ? std::strerror(errno) : "short write";
  }
}

}  // namespace

void AviWriterOptions::Check() const {
  if (width == 0 || height == 0 || width > 65535 || height > 65535)
    ThrowInputError(
        "avi", "",
        "image size " + std::to_string(width) + "x" + std::to_string(height) + " out of range");
  if (codec != "MJPG" && codec != "YUY2")
    ThrowInputError("avi", "", "codec '" + codec + "' (expected MJPG or YUY2)");
  if (rate_numerator == 0 || rate_denominator == 0)
    ThrowInputError("avi", "", "frame rate must be positive");
}

AviWriter::AviWriter(const std::string& path, const AviWriterOptions& options)
    : path_(path), options_(options) {
  options_.Check();
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) ThrowInputError(path, "", std::string("cannot create: ") + std::strerror(errno));
  const std::uint32_t w = options_.width, h = options_.height;
  const bool yuy2 = options_.codec == "YUY2";
  const std::uint32_t image = yuy2 ? w * h * 2 : w * h * 3;
  std::vector<std::uint8_t> b;
  PutTag(&b, "RIFF");
  Put32(&b, kHeaderEnd - 8);
  PutTag(&b, "AVI ");
  PutTag(&b, "LIST");
  Put32(&b, 192);
  PutTag(&b, "hdrl");
  PutTag(&b, "avih");
  Put32(&b, 56);
  Put32(&b, static_cast<std::uint32_t>(1e6 * options_.rate_denominator / options_.rate_numerator));
  Put32(&b, 0);  // max bytes per second
  Put32(&b, 0);  // padding granularity
  Put32(&b, 0);  // flags (AVIF_HASINDEX once the index is written)
  Put32(&b, 0);  // total frames (patched)
  Put32(&b, 0);  // initial frames
  Put32(&b, 1);  // streams
  Put32(&b, 0);  // suggested buffer size (patched)
  Put32(&b, w);
  Put32(&b, h);
  for (int i = 0; i < 4; ++i) Put32(&b, 0);
  PutTag(&b, "LIST");
  Put32(&b, 116);
  PutTag(&b, "strl");
  PutTag(&b, "strh");
  Put32(&b, 56);
  PutTag(&b, "vids");
  PutTag(&b, yuy2 ? "YUY2" : "MJPG");
  Put32(&b, 0);                          // flags
  Put16(&b, 0);                          // priority
  Put16(&b, 0);                          // language
  Put32(&b, 0);                          // initial frames
  Put32(&b, options_.rate_denominator);  // scale
  Put32(&b, options_.rate_numerator);    // rate
  Put32(&b, 0);                          // start
  Put32(&b, 0);                          // length (patched)
  Put32(&b, 0);                          // suggested buffer size (patched)
  Put32(&b, 0xFFFFFFFFu);                // quality: default
  Put32(&b, 0);                          // sample size: variable
  Put16(&b, 0);
  Put16(&b, 0);
  Put16(&b, static_cast<std::uint16_t>(w));
  Put16(&b, static_cast<std::uint16_t>(h));
  PutTag(&b, "strf");
  Put32(&b, 40);
  Put32(&b, 40);
  Put32(&b, w);
  Put32(&b, h);
  Put16(&b, 1);
  Put16(&b, yuy2 ? 16 : 24);
  PutTag(&b, yuy2 ? "YUY2" : "MJPG");
  Put32(&b, image);
  for (int i = 0; i < 4; ++i) Put32(&b, 0);
  PutTag(&b, "LIST");
  Put32(&b, 4);
  PutTag(&b, "movi");
  MESHSTEER_CHECK(b.size() == kHeaderEnd) << b.size();
  const std::string err = WriteAll(fd_, b.data(), b.size());
  if (!err.empty()) {
    ::close(fd_);
    fd_ = -1;
    ThrowInputError(path, "", "cannot write: " + err);
  }
  end_ = kHeaderEnd;
}

AviWriter::~AviWriter() { Close(); }

std::string AviWriter::PatchHeader() {
  const std::uint32_t frames = static_cast<std::uint32_t>(frames_);
  for (const auto& [offset, value] :
       {std::pair<std::uint32_t, std::uint32_t>{kAvihTotalFrames, frames},
        {kStrhLength, frames},
        {kAvihBuffer, max_chunk_},
        {kStrhBuffer, max_chunk_},
        {kMoviSize, static_cast<std::uint32_t>(end_ - kMoviFourcc)},
        {kRiffSize, static_cast<std::uint32_t>(end_ - 8)}}) {
    const std::string err = PWrite32(fd_, offset, value);
    if (!err.empty()) return err;
  }
  return "";
}

std::string AviWriter::WriteFrame(const std::uint8_t* data, std::size_t size) {
  if (fd_ < 0 || closed_) return path_ + ": the file is closed";
  const std::uint64_t chunk = 8 + size + (size & 1);
  if (end_ + chunk + 16 * (frames_ + 1) + 8 > kMaxFile)
    return path_ + ": reached the 4 GB limit of an AVI file after " + std::to_string(frames_) +
           " frames";
  // The chunk goes in as 'JUNK' (which readers skip) and becomes '00dc' once all of it is on
  // disk: a kill in the middle of the write leaves no half frame for a reader to decode.
  std::vector<std::uint8_t> head;
  PutTag(&head, "JUNK");
  Put32(&head, static_cast<std::uint32_t>(size));
  std::string err = WriteAll(fd_, head.data(), head.size());
  if (err.empty()) err = WriteAll(fd_, data, size);
  if (err.empty() && (size & 1)) {
    const std::uint8_t pad = 0;
    err = WriteAll(fd_, &pad, 1);
  }
  if (!err.empty()) {
    // Cut back to the last whole frame so the file stays valid.
    if (::ftruncate(fd_, static_cast<off_t>(end_)) == 0)
      ::lseek(fd_, static_cast<off_t>(end_), SEEK_SET);
    return path_ + ": cannot write frame " + std::to_string(frames_ + 1) + ": " + err;
  }
  for (;;) {
    const ssize_t w = ::pwrite(fd_, "00dc", 4, static_cast<off_t>(end_));
    if (w == 4) break;
    if (w < 0 && errno == EINTR) continue;
    return path_ + ": cannot write frame " + std::to_string(frames_ + 1) + ": " +
           (w < 0 ? std::strerror(errno) : "short write");
  }
  PutTag(&index_, "00dc");
  Put32(&index_, 0x10);  // AVIIF_KEYFRAME
  Put32(&index_, static_cast<std::uint32_t>(end_ - kMoviFourcc));
  Put32(&index_, static_cast<std::uint32_t>(size));
  end_ += chunk;
  ++frames_;
  if (size > max_chunk_) max_chunk_ = static_cast<std::uint32_t>(size);
  err = PatchHeader();
  return err.empty() ? "" : path_ + ": cannot update the header: " + err;
}

std::string AviWriter::Close() {
  if (fd_ < 0 || closed_) return "";
  closed_ = true;
  std::vector<std::uint8_t> idx;
  PutTag(&idx, "idx1");
  Put32(&idx, static_cast<std::uint32_t>(index_.size()));
  std::string err = WriteAll(fd_, idx.data(), idx.size());
  if (err.empty()) err = WriteAll(fd_, index_.data(), index_.size());
  if (err.empty()) {
    // RIFF covers the index; movi does not.
    err =
        PWrite32(fd_, kRiffSize, static_cast<std::uint32_t>(end_ + idx.size() + index_.size() - 8));
    if (err.empty()) err = PWrite32(fd_, kAvihFlags, 0x10);  // AVIF_HASINDEX
  }
  if (::close(fd_) != 0 && err.empty()) err = std::strerror(errno);
  fd_ = -1;
  return err.empty() ? "" : path_ + ": " + err;
}

}  // namespace meshsteer::capture
