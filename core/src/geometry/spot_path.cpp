#include <cmath>
#include <limits>
#include <string>

#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh.h"
#include "fieldsense/geometry/tool_path.h"
// The path follows the surface seen from above: found with the ray caster
// the camera uses, so that the estimator, the ground truth and what the
// camera sees agree on where the surface is to float precision.
#include "fieldsense/sensing/visibility.h"

namespace fieldsense::geometry {
namespace {

void positive(const char* key, double v) {
  if (!(v > 0 && std::isfinite(v))) throw InputError(std::string("mesh_spot_path: ") + key + " = " + std::to_string(v) + ": must be > 0 and finite");
}

}  // namespace

ToolPath mesh_spot_path(const TriangleMesh& mesh, double h, double duration, double power, double speed) {
  positive("h", h);
  positive("duration", duration);
  positive("speed", speed);
  // Along x over the middle of the object, on the surface seen from above,
  // one point per cell.
  const Eigen::AlignedBox3d bb = bounding_box(mesh);
  const sensing::RaycastScene scene(mesh);
  std::vector<ScanRow> rows;
  const double y = bb.center().y(), top = bb.max().z() + 1.0;
  for (double x = bb.min().x() + 2 * h; x <= bb.max().x() - 2 * h; x += h) {
    const double t = scene.first_hit({x, y, top}, -Eigen::Vector3d::UnitZ(), 0.0, std::numeric_limits<double>::infinity());
    if (!std::isfinite(t)) continue;
    const Eigen::Vector3d p(x, y, top - t);
    rows.push_back(rows.empty() ? ScanRow{1, p, 0.0, 0.0} : ScanRow{0, p, power, speed});
  }
  if (rows.size() < 2) throw InputError("mesh_spot_path: the spot finds no surface to travel over (fewer than two points of the mesh's top every " + std::to_string(h) + " m along x)");
  // Then the spot rests (off) until `duration`: the scenario lasts
  // `duration` s, or the path's time if that is longer.
  const double path_end = tool_path_from_rows(rows).end_time();
  rows.push_back({1, rows.back().p, 0.0, std::max(0.0, duration - path_end)});
  return tool_path_from_rows(rows);
}

}  // namespace fieldsense::geometry
