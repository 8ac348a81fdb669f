// fieldsense version and build information.
// What `fieldsense --version` prints and what installed consumers can query.
#pragma once

#include <string>

namespace fieldsense {

/// Semantic version of the core library, e.g. "0.1.0".
const char* version();
/// Git commit the library was built from (12 hex digits, "-dirty" if the
/// work tree had uncommitted changes, "unknown" outside a git checkout).
const char* git_commit();
/// Versions of the numerical libraries compiled in, e.g.
/// "CHOLMOD 3.0.14, SUNDIALS 6.4.1, Eigen 3.4.0".
std::string dependency_versions();

}  // namespace fieldsense
