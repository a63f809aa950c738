#pragma once

#include <string_view>

namespace ratem {

// True when `name` is a valid modality name: 1 to 32 characters of
// [A-Za-z0-9_.-]. The one rule for config files, datagrams and input files.
inline bool IsValidModalityName(std::string_view name) {
  if (name.empty() || name.size() > 32)
    return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok)
      return false;
  }
  return true;
}

}  // namespace ratem
