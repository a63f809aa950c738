#include "session_keys.h"

#include "net/codec.h"
#include "net/session.h"

namespace ratem::tools {

void AddSessionFlags(CLI::App& app, SessionFlags& flags, const std::string& key_help,
                     const std::string& identity_help) {
  app.add_option("--key-file", flags.key_file, key_help);
  app.add_option("--identity", flags.identity_file, identity_help);
  app.add_option("--accept", flags.accept_files,
                 "with --identity: a daemon's public identity file (the .pub of its "
                 "identity.key_file) (may repeat)");
}

std::optional<SessionKeys> LoadSessionKeys(const SessionFlags& flags,
                                           std::string_view shared_name) {
  if (!flags.identity_file.empty() && !flags.key_file.empty()) {
    throw SessionUsageError("--identity and " + flags.key_flag +
                            " are two ways to key the sessions: give one (--identity with "
                            "--accept, or the shared key alone)");
  }
  if (!flags.identity_file.empty() && flags.accept_files.empty()) {
    throw SessionUsageError(
        "--identity needs --accept PUBFILE: the public identity file (the .pub of its "
        "identity.key_file) of each daemon this tool is to talk to");
  }
  if (flags.identity_file.empty() && !flags.accept_files.empty()) {
    throw SessionUsageError("--accept goes with --identity FILE (this tool's own identity)");
  }
  if (!flags.identity_file.empty()) {
    SessionKeys keys;
    keys.self = net::LoadIdentityFile(flags.identity_file);
    for (const std::string& path : flags.accept_files)
      keys.accepted.push_back(net::LoadPublicFile(path));
    keys.how = "identity " + keys.self.name + " (" + flags.identity_file + ")";
    return keys;
  }
  if (!flags.key_file.empty()) {
    const net::Key key = net::LoadKeyFile(flags.key_file);
    SessionKeys keys;
    keys.self = net::SharedIdentity(key, shared_name);
    keys.accepted = net::SharedAccepted(key);
    keys.how = "the shared key " + flags.key_file;
    return keys;
  }
  return std::nullopt;
}

std::string NoAnswerHint(const std::string& address, std::string_view their_keys) {
  return "no handshake answer from " + address +
         ": is this tool's key (the .pub of --identity, or --key-file) accepted there (" +
         std::string(their_keys) + ")?";
}

std::string UnconfirmedHint(const net::SessionCounters& c, const UnconfirmedWords& words) {
  if (c.handshakes_completed > 0)
    return "";
  if (c.handshakes_answered > 0)
    return words.answered;
  if (c.handshakes_refused > 0)
    return words.refused_before + std::to_string(c.handshakes_refused) + words.refused_after;
  return words.none;
}

}  // namespace ratem::tools
