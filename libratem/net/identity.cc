#include "net/identity.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "common/names.h"

namespace ratem::net {
namespace {

constexpr std::string_view kSecretTag = "ratem-identity";
constexpr std::string_view kPublicTag = "ratem-public";

std::string ToBase64(const std::uint8_t* data, std::size_t size) {
  std::string out(sodium_base64_ENCODED_LEN(size, sodium_base64_VARIANT_ORIGINAL), '\0');
  sodium_bin2base64(out.data(), out.size(), data, size, sodium_base64_VARIANT_ORIGINAL);
  out.resize(std::strlen(out.c_str()));
  return out;
}

// Decodes exactly 32 bytes of base64; false otherwise.
bool FromBase64(std::string_view text, std::array<std::uint8_t, 32>& out) {
  std::size_t n = 0;
  const char* end = nullptr;
  if (sodium_base642bin(out.data(), out.size(), text.data(), text.size(), nullptr, &n, &end,
                        sodium_base64_VARIANT_ORIGINAL) != 0)
    return false;
  return n == out.size() && end == text.data() + text.size();
}

// Splits "TAG 1 NAME BASE64" (one line, one trailing newline allowed) into
// name and key; throws std::invalid_argument saying what is wrong.
void ParseLine(std::string_view text, std::string_view tag, std::string& name,
               std::array<std::uint8_t, 32>& key) {
  if (!text.empty() && text.back() == '\n')
    text.remove_suffix(1);
  if (text.find('\n') != std::string_view::npos)
    throw std::invalid_argument("must be one line");
  std::vector<std::string_view> words;
  while (!text.empty()) {
    const std::size_t space = text.find(' ');
    words.push_back(text.substr(0, space));
    text = space == std::string_view::npos ? std::string_view() : text.substr(space + 1);
  }
  if (words.size() != 4 || words[0] != tag || words[1] != "1")
    throw std::invalid_argument("must read \"" + std::string(tag) +
                                " 1 NAME KEY\" (ratemctl keygen --identity writes it)");
  if (!IsValidModalityName(words[2]))
    throw std::invalid_argument("name \"" + std::string(words[2]) +
                                "\" is not 1 to 32 of [A-Za-z0-9_.-]");
  if (!FromBase64(words[3], key))
    throw std::invalid_argument("the key is not 32 bytes of base64");
  name = std::string(words[2]);
}

// Reads a small file whole; `secret`: refuse group or other access.
std::string ReadSmallFile(const std::string& path, bool secret, const char* what) {
  const auto fail = [&](const std::string& why) {
    throw std::runtime_error(std::string(what) + " " + path + ": " + why);
  };
  const int fd = OpenForReading(path, secret, what);
  std::string text(512, '\0');
  const ssize_t n = ::read(fd, text.data(), text.size());
  ::close(fd);
  if (n < 0)
    fail("cannot read it");
  if (static_cast<std::size_t>(n) == text.size())
    fail("is too long for an identity file");
  text.resize(static_cast<std::size_t>(n));
  return text;
}

void WriteExclusive(const std::string& path, const std::string& text, mode_t mode,
                    const char* what) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0)
    throw std::runtime_error(std::string(what) + " " + path + ": " + std::strerror(errno));
  const ssize_t n = ::write(fd, text.data(), text.size());
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (n != static_cast<ssize_t>(text.size()) || !synced) {
    ::unlink(path.c_str());
    throw std::runtime_error(std::string(what) + " " + path + ": cannot write it");
  }
}

}  // namespace

std::string FormatPublic(const PublicIdentity& id) {
  return std::string(kPublicTag) + " 1 " + id.name + " " +
         ToBase64(id.public_key.data(), id.public_key.size()) + "\n";
}

PublicIdentity ParsePublic(std::string_view text) {
  PublicIdentity id;
  ParseLine(text, kPublicTag, id.name, id.public_key);
  return id;
}

void WriteNewIdentity(const std::string& secret_path, std::string_view name) {
  EnsureSodium();
  if (!IsValidModalityName(name))
    throw std::runtime_error("identity name \"" + std::string(name) +
                             "\" is not 1 to 32 of [A-Za-z0-9_.-]");
  const std::string public_path = secret_path + ".pub";
  struct stat st {};
  if (::stat(public_path.c_str(), &st) == 0)
    throw std::runtime_error("public identity file " + public_path + ": File exists");
  std::array<std::uint8_t, 32> seed{};
  randombytes_buf(seed.data(), seed.size());
  Identity id;
  crypto_sign_seed_keypair(id.public_key.data(), id.secret.data(), seed.data());
  std::string secret_text = std::string(kSecretTag) + " 1 " + std::string(name) + " " +
                            ToBase64(seed.data(), seed.size()) + "\n";
  sodium_memzero(seed.data(), seed.size());
  sodium_memzero(id.secret.data(), id.secret.size());
  try {
    WriteExclusive(secret_path, secret_text, 0600, "identity file");
  } catch (...) {
    sodium_memzero(secret_text.data(), secret_text.size());
    throw;
  }
  sodium_memzero(secret_text.data(), secret_text.size());
  // The public half is written aside and linked into place, so that a
  // daemon waiting for it never reads half of it.
  const std::string aside = public_path + ".new-" + std::to_string(::getpid());
  ::unlink(aside.c_str());
  try {
    WriteExclusive(aside, FormatPublic({std::string(name), id.public_key}), 0644,
                   "public identity file");
  } catch (...) {
    ::unlink(secret_path.c_str());
    throw;
  }
  const int linked = ::link(aside.c_str(), public_path.c_str());
  const int error = errno;
  ::unlink(aside.c_str());
  if (linked != 0) {
    ::unlink(secret_path.c_str());
    throw std::runtime_error("public identity file " + public_path + ": " + std::strerror(error));
  }
}

Identity LoadIdentityFile(const std::string& path) {
  EnsureSodium();
  std::string text = ReadSmallFile(path, true, "identity file");
  Identity id;
  std::array<std::uint8_t, 32> seed{};
  try {
    ParseLine(text, kSecretTag, id.name, seed);
  } catch (const std::invalid_argument& e) {
    sodium_memzero(text.data(), text.size());
    throw std::runtime_error("identity file " + path + ": " + e.what());
  }
  sodium_memzero(text.data(), text.size());
  crypto_sign_seed_keypair(id.public_key.data(), id.secret.data(), seed.data());
  sodium_memzero(seed.data(), seed.size());
  return id;
}

PublicIdentity LoadPublicFile(const std::string& path) {
  const std::string text = ReadSmallFile(path, false, "public identity file");
  try {
    return ParsePublic(text);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("public identity file " + path + ": " + e.what());
  }
}

Identity SharedIdentity(const Key& key, std::string_view name) {
  EnsureSodium();
  static constexpr char kPersonal[crypto_generichash_blake2b_PERSONALBYTES] = "ratem-psk-id-v1";
  std::array<std::uint8_t, 32> seed{};
  crypto_generichash_blake2b_salt_personal(seed.data(), seed.size(), nullptr, 0, key.bytes.data(),
                                           key.bytes.size(), nullptr,
                                           reinterpret_cast<const unsigned char*>(kPersonal));
  Identity id;
  id.name = std::string(name);
  crypto_sign_seed_keypair(id.public_key.data(), id.secret.data(), seed.data());
  sodium_memzero(seed.data(), seed.size());
  return id;
}

std::vector<PublicIdentity> SharedAccepted(const Key& key) {
  Identity id = SharedIdentity(key, "");
  sodium_memzero(id.secret.data(), id.secret.size());
  return {PublicIdentity{"", id.public_key}};
}

std::string ShortKey(const PublicKey& key) {
  char text[17];
  for (int i = 0; i < 8; ++i)
    std::snprintf(text + 2 * i, 3, "%02x", key[static_cast<std::size_t>(i)]);
  return text;
}

}  // namespace ratem::net
