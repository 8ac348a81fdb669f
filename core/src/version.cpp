#include "fieldsense/version.h"

#include <Eigen/Core>
#include <cholmod.h>
#include <sundials/sundials_config.h>

namespace fieldsense {

const char* version() { return FIELDSENSE_VERSION; }

std::string dependency_versions() {
  int v[3] = {0, 0, 0};
  cholmod_version(v);  // the library actually loaded, not the header we saw
  return "CHOLMOD " + std::to_string(v[0]) + "." + std::to_string(v[1]) + "." + std::to_string(v[2]) +
         ", SUNDIALS " SUNDIALS_VERSION ", Eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
         std::to_string(EIGEN_MAJOR_VERSION) + "." + std::to_string(EIGEN_MINOR_VERSION);
}

}  // namespace fieldsense
