#pragma once

// The session flags of a tool, apart from the keys they load
// (session_keys.h): plain types and CLI11 only, so that C++17 code (the ROS
// side of ratem-ros) takes them too.

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace ratem::tools {

// The flags of a tool that speaks sessions, by their names in its messages.
struct SessionFlags {
  std::string identity_file;              // --identity
  std::vector<std::string> accept_files;  // --accept (repeatable)
  std::string key_file;                   // the shared key (--key-file)
  std::string key_flag = "--key-file";    // its name on this tool's command line
};

// Adds the session flags to `app`, bound to `flags`: --key-file with
// `key_help`, --identity with `identity_help`, then --accept (repeatable).
void AddSessionFlags(CLI::App& app, SessionFlags& flags, const std::string& key_help,
                     const std::string& identity_help);

}  // namespace ratem::tools
