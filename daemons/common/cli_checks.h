#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <string>

namespace ratem::tools {

// A CLI11 check: the value is a finite number > 0.
inline CLI::Validator PositiveNumber() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double v = 0;
        return CLI::detail::lexical_cast(text, v) && v > 0 && std::isfinite(v)
                   ? std::string()
                   : "must be a number > 0, not '" + text + "'";
      },
      "POSITIVE");
}

}  // namespace ratem::tools
