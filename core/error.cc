#include "core/error.h"

#include <cstdlib>
#include <iostream>

namespace meshsteer {

void ThrowInputError(const std::string& file, const std::string& where,
                     const std::string& message) {
  std::string text = file;
  if (!where.empty()) text += (text.empty() ? "" : ": ") + where;
  text += (text.empty() ? "" : ": ") + message;
  throw InputError(text);
}

std::string AtByte(std::uint64_t offset) { return "byte " + std::to_string(offset); }
std::string AtLine(std::uint64_t line_1based) { return "line " + std::to_string(line_1based); }
std::string AtFrame(std::uint64_t frame_1based) { return "frame " + std::to_string(frame_1based); }

namespace internal {

CheckFailure::CheckFailure(const char* file, int line, const char* condition) {
  stream_ << file << ":" << line << ": check failed: " << condition << " ";
}

CheckFailure::~CheckFailure() {
  std::cerr << stream_.str() << std::endl;
  std::abort();
}

}  // namespace internal
}  // namespace meshsteer
