// The factories of the policies, one per source file in this folder; the
// registry in ../policy.cpp lists them by name.
#pragma once

#include <memory>

#include "fieldsense/planning/policy.h"

namespace fieldsense::planning::policies {

std::unique_ptr<Policy> make_fixed(const ViewOptions& options);
std::unique_ptr<Policy> make_random(const ViewOptions& options);
std::unique_ptr<Policy> make_max_value(const ViewOptions& options);
std::unique_ptr<Policy> make_max_uncertainty(const ViewOptions& options);
std::unique_ptr<Policy> make_max_information(const ViewOptions& options);
std::unique_ptr<Policy> make_information_rate(const ViewOptions& options);

}  // namespace fieldsense::planning::policies
