#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "net/codec.h"

namespace ratem::net {

// An Ed25519 public key: who signs a handshake (libratem/net/session.h).
using PublicKey = std::array<std::uint8_t, 32>;

// A party's own identity: a name bound to an Ed25519 key pair. Its handshakes
// are signed with `secret`; their ephemeral X25519 keys give the session keys.
struct Identity {
  std::string name;  // a modality name (names.h); a daemon's is its node.name
  PublicKey public_key{};
  std::array<std::uint8_t, 64> secret{};  // libsodium's crypto_sign secret key
};

// Someone a port accepts: a name bound to a public key. An empty name, which
// only the shared-key mode uses, accepts whatever name the handshake claims.
struct PublicIdentity {
  std::string name;
  PublicKey public_key{};
};

// The identity files (`ratemctl keygen --identity NAME FILE`): one line each,
//   secret (FILE, mode 0600):  "ratem-identity 1 NAME BASE64-OF-32-BYTE-SEED"
//   public (FILE.pub):         "ratem-public 1 NAME BASE64-OF-32-BYTE-KEY"
// The public file is what other hosts list (net.peer_keys, input.sensor_keys,
// output.listener_keys, ratemctl listen --accept).

// Writes a new identity named `name` to `secret_path` (mode 0600) and its
// public half to `secret_path + ".pub"` (mode 0644). Refuses to overwrite
// either, and refuses an invalid name. Throws std::runtime_error naming the
// file.
void WriteNewIdentity(const std::string& secret_path, std::string_view name);

// Reads a secret identity file: the format above, not readable or writable by
// group or others. Throws std::runtime_error naming the file and what is
// wrong.
Identity LoadIdentityFile(const std::string& path);

// Reads a public identity file. Throws std::runtime_error naming the file.
PublicIdentity LoadPublicFile(const std::string& path);

// Parses the text of a public identity file; throws std::invalid_argument
// saying what is wrong.
PublicIdentity ParsePublic(std::string_view text);
// The line of a public identity file for `id`.
std::string FormatPublic(const PublicIdentity& id);

// The shared-key mode: every holder of `key` has the same identity, its seed
// derived from the key (BLAKE2b, personalised), under the name given. Its
// accepted list is SharedAccepted(key): that one public key, any name.
Identity SharedIdentity(const Key& key, std::string_view name);
std::vector<PublicIdentity> SharedAccepted(const Key& key);

// The short text of a public key for logs: the first 8 bytes in hex.
std::string ShortKey(const PublicKey& key);

}  // namespace ratem::net
