// Helpers shared by the mesh format implementations (not part of the public API).
#ifndef MESHSTEER_TRANSFER_MESH_IO_INTERNAL_H_
#define MESHSTEER_TRANSFER_MESH_IO_INTERNAL_H_

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace meshsteer::internal {

// The whole file; InputError naming it if it cannot be read (or is a folder).
std::string ReadWholeFile(const std::string& path);

// Writes `bytes` to `path` atomically (AtomicOutputFile). Unless `overwrite`, an existing file
// is an InputError.
void WriteFileAtomically(const std::filesystem::path& path, const std::string& bytes,
                         bool overwrite);

// Appends the shortest decimal that reads back as exactly `value`.
void AppendShortestDouble(std::string* out, double value);

// `text` shortened to at most `max_chars` printable characters for error messages (non-
// printable bytes shown as '?').
std::string Excerpt(std::string_view text, std::size_t max_chars = 40);

inline const char* AsChars(const std::uint8_t* data) { return reinterpret_cast<const char*>(data); }

// Lower-case extension with the dot (".obj"), or "" if none.
std::string LowerExtension(const std::filesystem::path& path);

}  // namespace meshsteer::internal

#endif  // MESHSTEER_TRANSFER_MESH_IO_INTERNAL_H_
