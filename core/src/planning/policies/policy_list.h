// The policies by name, in the order policy_names() gives them: one line
// FIELDSENSE_POLICY(name) per policy, whose factory
//   std::unique_ptr<Policy> make_<name>(const ViewOptions&)
// is defined in a source file of this folder (CMake compiles every one).
// Included by policies.h (the declarations) and ../policy.cpp (the
// registry); no include guard on purpose.
FIELDSENSE_POLICY(fixed)
FIELDSENSE_POLICY(random)
FIELDSENSE_POLICY(max_value)
FIELDSENSE_POLICY(max_uncertainty)
FIELDSENSE_POLICY(max_information)
FIELDSENSE_POLICY(information_rate)
FIELDSENSE_POLICY(error_rate)
