#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <string>
#include <utility>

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

// Adds the option `name` to `app`, bound to `value`: a number > 0
// (PositiveNumber), its default shown in --help.
template <typename T>
CLI::Option* AddPositiveOption(CLI::App& app, std::string name, T& value, std::string help) {
  return app.add_option(std::move(name), value, std::move(help))
      ->capture_default_str()
      ->check(PositiveNumber());
}

// Adds --rate, the even spacing of a CARMEN log's or a ROS bag's scans, bound
// to `hz` (0 when not given: the log's own timestamps).
inline CLI::Option* AddLogRateOption(CLI::App& app, double& hz) {
  return app
      .add_option("--rate", hz,
                  "with --carmen or --rosbag: ignore the log's timestamps (needed where they do "
                  "not advance) and space its scans evenly at HZ scans a second, in file order")
      ->check(PositiveNumber());
}

}  // namespace ratem::tools
