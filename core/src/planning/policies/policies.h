// The factories of the policies (policy_list.h names them; each is defined
// in a source file of this folder); the registry in ../policy.cpp maps the
// names to them.
#pragma once

#include <memory>

#include "fieldsense/planning/policy.h"

namespace fieldsense::planning::policies {

#define FIELDSENSE_POLICY(name) std::unique_ptr<Policy> make_##name(const ViewOptions& options);
#include "policy_list.h"
#undef FIELDSENSE_POLICY

}  // namespace fieldsense::planning::policies
