#include <algorithm>
#include <cctype>
#include <filesystem>

#include "apps/commands.h"

namespace meshsteer {

FileKind ClassifyPath(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return FileKind::kMesh;
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (MarkerFormatFromPath(path)) return FileKind::kMarkers;
  for (const char* e : {".obj", ".ply", ".off", ".glb", ".gltf", ".pc2"}) {
    if (ext == e) return FileKind::kMesh;
  }
  for (const char* e : {".yaml", ".yml", ".xml"}) {
    if (ext == e) return FileKind::kRig;
  }
  return FileKind::kUnknown;
}

}  // namespace meshsteer
