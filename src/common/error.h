// The one exception type for errors a user can act on: bad input files, bad flags, bad requests.
// Its message says what is wrong and where; programs print it and exit non-zero.
#pragma once

#include <stdexcept>
#include <string>

namespace lf {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace lf
