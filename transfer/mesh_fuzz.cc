// libFuzzer target for every mesh reader. The first byte selects the reader (mod 6):
//   0 OBJ, 1 PLY, 2 OFF, 3 glTF (GLB or JSON), 4 glTF resampled at 60 Hz and welded,
//   5 PC2 with a small triangle topology (a point set if the file has fewer than 3 points).
// The rest is the file. Readers may only succeed or throw InputError; anything else (a crash,
// a sanitizer report, another exception) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "transfer/mesh_io.h"

// Smaller than the default (2^27) so that legitimate-but-huge expansions (a long animation
// resampled at 60 Hz) stay fast under the sanitizers; the limit itself is what is tested.
constexpr std::int64_t kMaxCoordinates = std::int64_t{1} << 22;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int selector = data[0] % 6;
  const std::uint8_t* file = data + 1;
  const std::size_t file_size = size - 1;
  const std::string name = "fuzz";
  try {
    switch (selector) {
      case 0:
        meshsteer::ParseObj(file, file_size, name);
        break;
      case 1:
        meshsteer::ParsePly(file, file_size, name);
        break;
      case 2:
        meshsteer::ParseOff(file, file_size, name);
        break;
      case 3: {
        meshsteer::MeshReadOptions options;
        options.max_sequence_coordinates = kMaxCoordinates;
        meshsteer::ParseGltf(file, file_size, name, options);
        break;
      }
      case 4: {
        meshsteer::MeshReadOptions options;
        options.max_sequence_coordinates = kMaxCoordinates;
        options.gltf_sample_rate_hz = 60;
        options.gltf_weld_vertices = true;
        meshsteer::ParseGltf(file, file_size, name, options);
        break;
      }
      default: {
        meshsteer::MeshTopology triangle;
        triangle.AddFace({0, 1, 2});
        try {
          meshsteer::ParsePc2(file, file_size, name, &triangle);
        } catch (const meshsteer::InputError&) {
          meshsteer::ParsePc2(file, file_size, name, nullptr);
        }
        break;
      }
    }
  } catch (const meshsteer::InputError&) {
    // Expected for bad input.
  }
  return 0;
}
