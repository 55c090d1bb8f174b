// Marker spec: the paper's correspondence map tau (marker name -> mesh vertex) and marker graph
// (a nearly rigid reference edge and limbs = simple paths of markers), read from YAML:
//
//   markers:                  # name in the marker files -> vertex of the mesh (0-based)
//     withers: 2884
//     sacrum: 21
//   reference: [sacrum, withers]
//   limbs:
//     - [withers, hoof_fl]
//
// `reference` and `limbs` are optional; without them the model derives them from the virtual
// skeleton (model.h, DeriveMarkerGraph).
#ifndef MESHSTEER_TRANSFER_MARKER_SPEC_H_
#define MESHSTEER_TRANSFER_MARKER_SPEC_H_

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/marker_trajectories.h"

namespace meshsteer {

struct MarkerSpec {
  std::vector<std::string> names;  // marker names, in file order
  std::vector<int> vertices;       // vertices[i] = tau(names[i]), 0-based
  // Indices into `names` (set by the parser from names; may also be set directly).
  std::optional<std::pair<int, int>> reference;
  std::vector<std::vector<int>> limbs;  // each a simple path of >= 2 distinct markers

  int num_markers() const { return static_cast<int>(names.size()); }
  // Index of a marker by name, or -1.
  int Find(const std::string& name) const;
};

// Parses YAML text; `source` names the file in error messages. Throws InputError on YAML
// syntax errors, a missing or empty `markers` map, non-integer or negative vertices, repeated
// names, unknown names in `reference`/`limbs`, a reference that is not two distinct markers,
// and limbs that are not simple paths (fewer than 2 markers or a repeated marker).
MarkerSpec ParseMarkerSpec(const std::string& yaml_text, const std::string& source);
MarkerSpec ReadMarkerSpec(const std::string& path);
// YAML text that ParseMarkerSpec reads back to the same spec.
std::string FormatMarkerSpec(const MarkerSpec& spec);

// Structural checks of a spec built in code (the parser's checks) plus vertex range against a
// mesh of `num_vertices` vertices. Throws InputError naming `source`.
void CheckMarkerSpec(const MarkerSpec& spec, int num_vertices, const std::string& source);

// Column index in `markers` of every spec marker (by exact name). Throws InputError naming
// `markers_source` and listing the spec markers the trajectories lack.
std::vector<int> MatchSpecMarkers(const MarkerSpec& spec, const MarkerTrajectories& markers,
                                  const std::string& markers_source);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_MARKER_SPEC_H_
