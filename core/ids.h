// Identifiers passed between stages. Plain integers with names, so that a camera id cannot be
// passed where a marker id is expected without a visible conversion.
#ifndef MESHSTEER_CORE_IDS_H_
#define MESHSTEER_CORE_IDS_H_

#include <cstdint>
#include <functional>

namespace meshsteer {

template <typename Tag>
struct Id {
  std::int32_t value = -1;
  constexpr Id() = default;
  constexpr explicit Id(std::int32_t v) : value(v) {}
  constexpr bool valid() const { return value >= 0; }
  friend constexpr bool operator==(Id a, Id b) { return a.value == b.value; }
  friend constexpr bool operator!=(Id a, Id b) { return a.value != b.value; }
  friend constexpr bool operator<(Id a, Id b) { return a.value < b.value; }
};

struct CameraTag {};
struct MarkerTag {};
struct PartTag {};

using CameraId = Id<CameraTag>;  // index of a camera in a CameraRig
using MarkerId = Id<MarkerTag>;  // index of a marker in a MarkerTrajectories / marker spec
using PartId = Id<PartTag>;      // index of a near-rigid part of a segmented mesh

}  // namespace meshsteer

template <typename Tag>
struct std::hash<meshsteer::Id<Tag>> {
  std::size_t operator()(meshsteer::Id<Tag> id) const noexcept {
    return std::hash<std::int32_t>()(id.value);
  }
};

#endif  // MESHSTEER_CORE_IDS_H_
