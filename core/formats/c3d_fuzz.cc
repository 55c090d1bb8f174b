// libFuzzer target for the C3D reader: any input must either parse or throw InputError (no
// crash, hang, huge allocation, sanitizer report or other exception).
//
//   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DMESHSTEER_BUILD_FUZZERS=ON \
//       -DMESHSTEER_BUILD_TESTS=OFF -DMESHSTEER_BUILD_BENCHMARKS=OFF
//   cmake --build build-fuzz --target c3d_fuzz
//   build-fuzz/core/formats/c3d_fuzz -max_total_time=60 CORPUS_DIR   (seed: a few .c3d files)
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "core/formats/c3d.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    meshsteer::C3dInfo info;
    const meshsteer::MarkerTrajectories t = meshsteer::ParseC3d(data, size, "fuzz.c3d", &info);
    // Touch the result so that the decoding is not optimised away.
    volatile int valid = t.CountValid();
    (void)valid;
  } catch (const meshsteer::InputError&) {
  }
  return 0;
}
