#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace ratem {

// Thrown when an options value is invalid. The message always starts with
// the full name of the offending parameter, as it is spelled in a config
// file ("mapping.alpha_low"), so that a user can find it.
class OptionsError : public std::invalid_argument {
 public:
  OptionsError(const std::string& parameter, const std::string& problem)
      : std::invalid_argument(parameter + ": " + problem), parameter_(parameter) {}

  // The full name of the offending parameter, e.g. "clustering.precision".
  const std::string& parameter() const { return parameter_; }

 private:
  std::string parameter_;
};

// Throws OptionsError(parameter, problem + " (got <value>)") unless `ok`.
template <typename T>
void Require(bool ok, const std::string& parameter, const std::string& problem, const T& value) {
  if (!ok) {
    std::ostringstream s;
    s << problem << " (got " << value << ")";
    throw OptionsError(parameter, s.str());
  }
}

}  // namespace ratem
