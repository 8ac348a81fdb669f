// Where the tests and benchmarks of this build find the repository, its
// data, the executable and the ground-truth cache they share. The paths
// live in one generated file (build_paths.cpp.in) rather than in every
// target's compile flags, so that the other translation units compile the
// same in any checkout and ccache serves them across checkouts.
#pragma once

#include <string>

namespace fieldsense::build_paths {

std::string source_dir();   ///< the repository's root
std::string data_dir();     ///< its data/ (the bunny mesh)
std::string truth_cache();  ///< the ground-truth cache the tests and benchmarks share
std::string executable();   ///< the fieldsense executable ("" without the runner)

}  // namespace fieldsense::build_paths
