#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace ratem::tools {

// What the tools print as JSON: an object whose keys keep the order they were
// set in (the README lists them so; scripts/experiments.sh splits ratem-sim's
// report on it).
using JsonObject = nlohmann::ordered_json;

// `j` as one line of JSON without spaces. A number that is not finite prints
// as null; a string that is not valid UTF-8 (a file name is any bytes) gets
// U+FFFD for each invalid byte instead of an exception; control bytes are
// escaped (\n, \u001b).
inline std::string JsonLine(const JsonObject& j) {
  return j.dump(-1, ' ', false, JsonObject::error_handler_t::replace);
}

}  // namespace ratem::tools
