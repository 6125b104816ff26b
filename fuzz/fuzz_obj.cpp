// libFuzzer target: the Wavefront OBJ reader (exporting::parseObj).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "sonomap/export/mesh_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto mesh = sonomap::exporting::parseObj(text, "fuzz.obj");
  if (!mesh) {
    if (mesh.error().message.rfind("fuzz.obj: ", 0) != 0) __builtin_trap();
    return 0;
  }
  // Accepted meshes are consistent: indices in range, one color per vertex or none.
  for (const auto& t : mesh->triangles) {
    for (auto v : t.vertices)
      if (v >= mesh->vertices.size()) __builtin_trap();
    if (t.material >= mesh->material_names.size()) __builtin_trap();
  }
  if (!mesh->colors.empty() && mesh->colors.size() != mesh->vertices.size()) __builtin_trap();
  if (mesh->material_names.size() != mesh->material_origins.size()) __builtin_trap();
  return 0;
}
