// Mesh refinement for the large-mesh experiments: Loop subdivision (smooth,
// C. Loop 1987) and midpoint subdivision (keeps the geometry exactly).
// Each level quadruples the faces; the bunny refined 3× has ~118k vertices.
#pragma once

#include "fieldsense/geometry/mesh.h"

namespace fieldsense::geometry {

enum class SubdivisionScheme { kLoop, kMidpoint };

/// Applies `levels` rounds of subdivision. Boundary edges (open meshes) use
/// the standard crease rules. Deterministic: same input, same output order.
TriangleMesh subdivide(const TriangleMesh& mesh, int levels, SubdivisionScheme scheme = SubdivisionScheme::kLoop);

}  // namespace fieldsense::geometry
