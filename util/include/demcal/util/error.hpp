#pragma once
// Error kinds shared by every module (DEVELOPERS.md, "Errors by kind").
//  - InputError: the user gave something invalid. Raised before any work starts; the CLI maps it to
//    exit status 2. The message names the file, the JSON path and the allowed range.
//  - InvariantError: a programming error inside demcal (a broken invariant), never the user's
//  fault.
// Numerical failures of a run (NaN, blow-up, lost particles) are *not* exceptions: they are a run
// status with a reason, recorded by whoever ran it.
#include <stdexcept>
#include <string>

namespace demcal {

class InputError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

class InvariantError : public std::logic_error {
public:
  using std::logic_error::logic_error;
};

/// Checks an internal invariant; throws InvariantError with the condition text when it fails.
#define DEMCAL_ASSERT(cond, msg)                                                                   \
  do {                                                                                             \
    if (!(cond))                                                                                   \
      throw ::demcal::InvariantError(std::string("invariant violated: ") + #cond + ": " + (msg));  \
  } while (false)

} // namespace demcal
