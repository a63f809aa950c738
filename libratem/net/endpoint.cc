#include "net/endpoint.h"

#include <arpa/inet.h>
#include <net/if.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <cstring>

namespace ratem::net {
namespace {

bool LinkLocal(const std::array<std::uint8_t, 16>& b) {
  const bool unicast = b[0] == 0xfe && (b[1] & 0xc0) == 0x80;
  const bool multicast = b[0] == 0xff && (b[1] & 0x0f) == 0x02;
  return unicast || multicast;
}

}  // namespace

Address Address::V4(std::array<std::uint8_t, 4> b) {
  Address a;
  std::copy(b.begin(), b.end(), a.bytes.begin());
  return a;
}

Address Address::V6(const std::array<std::uint8_t, 16>& b, std::uint32_t scope) {
  Address a;
  a.bytes = b;
  a.v6 = true;
  a.scope = scope;
  return a;
}

bool Address::is_loopback() const {
  if (!v6)
    return bytes[0] == 127;
  for (std::size_t i = 0; i < 15; ++i) {
    if (bytes[i] != 0)
      return false;
  }
  return bytes[15] == 1;
}

bool Address::is_unspecified() const {
  const std::size_t n = v6 ? 16 : 4;
  return std::all_of(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n),
                     [](std::uint8_t b) { return b == 0; });
}

bool Address::is_multicast() const {
  return v6 ? bytes[0] == 0xff : (bytes[0] & 0xf0) == 0xe0;
}

bool Address::is_v4_mapped() const {
  if (!v6)
    return false;
  for (std::size_t i = 0; i < 10; ++i) {
    if (bytes[i] != 0)
      return false;
  }
  return bytes[10] == 0xff && bytes[11] == 0xff;
}

std::string Address::ToString() const {
  char text[INET6_ADDRSTRLEN + IF_NAMESIZE + 2] = {};
  if (::inet_ntop(v6 ? AF_INET6 : AF_INET, bytes.data(), text, sizeof text) == nullptr)
    return "?";
  std::string out = text;
  if (v6 && scope != 0) {
    char name[IF_NAMESIZE + 1] = {};
    if (LinkLocal(bytes) && ::if_indextoname(scope, name) != nullptr)
      out += std::string("%") + name;
    else
      out += "%" + std::to_string(scope);
  }
  return out;
}

std::optional<Address> MakeAddress(std::string_view text) {
  if (text.empty() || text.size() > INET6_ADDRSTRLEN + IF_NAMESIZE || text.find('\0') != text.npos)
    return std::nullopt;
  const std::string s(text);
  // IPv6 first, with an optional %scope, then IPv4 (as Asio's make_address).
  const std::size_t percent = s.find('%');
  const std::string host = s.substr(0, percent);
  std::array<std::uint8_t, 16> b{};
  if (::inet_pton(AF_INET6, host.c_str(), b.data()) == 1) {
    std::uint32_t scope = 0;
    if (percent != std::string::npos) {
      const std::string name = s.substr(percent + 1);
      if (LinkLocal(b))
        scope = ::if_nametoindex(name.c_str());
      if (scope == 0)
        scope = static_cast<std::uint32_t>(std::atoi(name.c_str()));
    }
    return Address::V6(b, scope);
  }
  std::array<std::uint8_t, 4> v4{};
  if (::inet_pton(AF_INET, s.c_str(), v4.data()) == 1)
    return Address::V4(v4);
  return std::nullopt;
}

std::optional<HostPort> ParseHostPort(std::string_view text) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string_view::npos)
    return std::nullopt;
  std::string_view host = text.substr(0, colon);
  const std::string_view digits = text.substr(colon + 1);
  if (digits.empty() || digits.size() > 5)
    return std::nullopt;
  unsigned port = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), port);
  if (ec != std::errc() || end != digits.data() + digits.size() || port < 1 || port > 65535)
    return std::nullopt;
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
    if (host.find_first_of("[]") != std::string_view::npos)
      return std::nullopt;
  } else if (host.find_first_of(":[]") != std::string_view::npos) {
    return std::nullopt;
  }
  if (host.empty())
    return std::nullopt;
  for (const char c : host) {
    if (c <= 0x20 || c > 0x7E)
      return std::nullopt;
  }
  return HostPort{std::string(host), static_cast<std::uint16_t>(port)};
}

std::optional<Endpoint> ParseEndpoint(std::string_view host_port) {
  const auto hp = ParseHostPort(host_port);
  if (!hp)
    return std::nullopt;
  const auto address = MakeAddress(hp->host == "localhost" ? "127.0.0.1" : hp->host);
  if (!address)
    return std::nullopt;
  return Endpoint(*address, hp->port);
}

Endpoint Normalise(const Endpoint& e) {
  if (e.address.is_v4_mapped())
    return {Address::V4({e.address.bytes[12], e.address.bytes[13], e.address.bytes[14],
                         e.address.bytes[15]}),
            e.port};
  return e;
}

std::string Text(const Endpoint& e) {
  if (e.address.is_v6())
    return "[" + e.address.ToString() + "]:" + std::to_string(e.port);
  return e.address.ToString() + ":" + std::to_string(e.port);
}

}  // namespace ratem::net
