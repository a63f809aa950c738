#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace ratem::io {

// A missing, unreadable or malformed log; the message names the file and, for
// a bad line, the line ("f.log:12: FLASER: ...").
class LogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Returns the lines of `path` without their trailing "\n" or "\r\n", gunzipping
// the file when it starts with the gzip magic and reading it as it is
// otherwise. Throws LogError naming the file when it is missing, unreadable or
// a corrupt or truncated gzip stream.
std::vector<std::string> ReadLines(const std::string& path);

}  // namespace ratem::io
