// meshsteer's one error policy.
//
// 1. Bad input from a user or a file: throw meshsteer::InputError (use the helpers below). The
//    message names the file, the place (byte offset, line, frame), what was expected and what
//    was found. Apps catch it, print one line on stderr and exit with a non-zero status.
// 2. Broken internal invariants (programming errors): MESHSTEER_CHECK(cond) << "details";
//    prints file:line and the message and aborts.
// 3. Expected failures (cannot triangulate, camera unplugged, solver did not converge): return
//    a Summary/Result struct or std::optional that the caller must look at. Never an exception.
#ifndef MESHSTEER_CORE_ERROR_H_
#define MESHSTEER_CORE_ERROR_H_

#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>

namespace meshsteer {

// Bad input: a file or an argument that does not hold what it should.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// "FILE: WHERE: MESSAGE" (WHERE may be empty). Examples of WHERE: "byte 512", "line 12",
// "frame 7", "marker 'LFHD'".
[[noreturn]] void ThrowInputError(const std::string& file, const std::string& where,
                                  const std::string& message);

// Convenience spellings of WHERE.
std::string AtByte(std::uint64_t offset);
std::string AtLine(std::uint64_t line_1based);
std::string AtFrame(std::uint64_t frame_1based);

namespace internal {
// Streams the message of a failed check, then aborts when destroyed.
class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition);
  [[noreturn]] ~CheckFailure();
  template <typename T>
  CheckFailure& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  std::ostringstream stream_;
};
}  // namespace internal

}  // namespace meshsteer

// Internal invariant. Usage: MESHSTEER_CHECK(i < n) << "i = " << i;
#define MESHSTEER_CHECK(condition) \
  if (condition) {                 \
  } else                           \
    ::meshsteer::internal::CheckFailure(__FILE__, __LINE__, #condition)

#endif  // MESHSTEER_CORE_ERROR_H_
