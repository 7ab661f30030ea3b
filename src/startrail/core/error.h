#pragma once
// The one exception type the library throws for bad input or impossible requests.
// Library code never exits; the CLI catches Error, prints what() and returns non-zero.
#include <stdexcept>
#include <string>

namespace startrail {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace startrail
