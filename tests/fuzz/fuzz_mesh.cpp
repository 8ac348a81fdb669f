// The mesh readers (OBJ through tinyobjloader, PLY ascii/binary, STL
// ascii/binary, OFF): the first byte picks the format, the rest is the file.
#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const char* const kExtensions[] = {".obj", ".ply", ".stl", ".off"};
  const std::string path = fieldsense::fuzz::write_input(std::string("mesh") + kExtensions[data[0] % 4], data + 1, size - 1);
  try {
    const auto r = fieldsense::geometry::read_mesh(path);
    (void)r.mesh.V.sum();  // the result is read, not only built
    (void)r.mesh.F.sum();
  } catch (const fieldsense::Error&) {
  }
  return 0;
}
