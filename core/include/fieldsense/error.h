// The one exception hierarchy of fieldsense (DESIGN.md "Interfaces").
// Every error thrown across a public API boundary derives from Error.
#pragma once

#include <stdexcept>
#include <string>

namespace fieldsense {

/// Base of all fieldsense exceptions. The message carries the context
/// (file, key, step, element) and the offending value.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// Bad caller input: a config key out of range, a malformed file, ...
class InputError : public Error {
 public:
  using Error::Error;
};

/// A numerical library (CHOLMOD, SUNDIALS, ...) reported a failure.
class NumericalError : public Error {
 public:
  using Error::Error;
};

/// Writing an output failed (a full disk, a file-size limit, no
/// permission): the message names the file.
class IoError : public Error {
 public:
  using Error::Error;
};

/// A broken internal invariant: a bug in fieldsense, never bad input.
class InternalError : public Error {
 public:
  using Error::Error;
};

}  // namespace fieldsense

/// Always-on invariant check (Drake's DRAKE_DEMAND habit): throws
/// InternalError naming the condition and the source location.
#define FIELDSENSE_DEMAND(cond)                                              \
  do {                                                                       \
    if (!(cond))                                                             \
      throw ::fieldsense::InternalError(std::string("invariant failed: ") + \
                                        #cond + " at " + __FILE__ + ":" +    \
                                        std::to_string(__LINE__));           \
  } while (0)
