#pragma once

#include <array>
#include <compare>
#include <concepts>
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>

namespace ratem::net {

// An IPv4 or IPv6 address as a value: what a peer, a sensor or a status
// client is known by. Pure (no sockets); the UDP transport converts it to
// and from the socket's own type.
struct Address {
  std::array<std::uint8_t, 16> bytes{};  // IPv4: the first 4
  bool v6 = false;
  std::uint32_t scope = 0;  // IPv6 scope id (link-local), 0: none

  Address() = default;
  static Address V4(std::array<std::uint8_t, 4> b);
  static Address V6(const std::array<std::uint8_t, 16>& b, std::uint32_t scope = 0);
  // From an address of the Networking TS's shape (boost::asio::ip::address):
  // code written against Asio's types converts implicitly.
  template <typename A>
  requires requires(const A& a) {
    { a.is_v4() } -> std::convertible_to<bool>;
    a.to_v4().to_bytes();
    a.to_v6().to_bytes();
    a.to_v6().scope_id();
  }
  Address(const A& a)  // NOLINT(google-explicit-constructor)
      : Address(a.is_v4()
                    ? V4(a.to_v4().to_bytes())
                    : V6(a.to_v6().to_bytes(), static_cast<std::uint32_t>(a.to_v6().scope_id()))) {}

  bool is_v4() const { return !v6; }
  bool is_v6() const { return v6; }
  bool is_loopback() const;     // 127.0.0.0/8, ::1
  bool is_unspecified() const;  // 0.0.0.0, ::
  bool is_multicast() const;    // 224.0.0.0/4, ff00::/8
  bool is_v4_mapped() const;    // ::ffff:a.b.c.d
  std::array<std::uint8_t, 4> v4_bytes() const { return {bytes[0], bytes[1], bytes[2], bytes[3]}; }

  // As boost::asio::ip::address::to_string writes it (inet_ntop).
  std::string ToString() const;

  auto operator<=>(const Address&) const = default;
  bool operator==(const Address&) const = default;
};

// A numeric IPv4 or IPv6 address ("127.0.0.1", "::1", "fe80::1%2"), as
// boost::asio::ip::make_address reads it; nullopt otherwise (no name lookup).
std::optional<Address> MakeAddress(std::string_view text);

// A host and port parsed from "host:port".
struct HostPort {
  std::string host;
  std::uint16_t port = 0;
};

// Splits "host:port" at its last colon; nullopt if malformed. The port is 1 to
// 5 decimal digits with a value in 1..65535; the host is non-empty, holds only
// printable ASCII other than space, and holds no colon unless it is an IPv6
// address in brackets ("[::1]:7000" gives host "::1").
std::optional<HostPort> ParseHostPort(std::string_view text);

// An address and a UDP port.
struct Endpoint {
  Address address;
  std::uint16_t port = 0;

  Endpoint() = default;
  Endpoint(const Address& a, std::uint16_t p) : address(a), port(p) {}

  auto operator<=>(const Endpoint&) const = default;
  bool operator==(const Endpoint&) const = default;
};

// "host:port" with a numeric host or "localhost" (127.0.0.1); nullopt when
// malformed (net::ParseHostPort) or the host is not a numeric address.
std::optional<Endpoint> ParseEndpoint(std::string_view host_port);

// An IPv4-mapped IPv6 endpoint (::ffff:a.b.c.d, as a dual-stack socket
// reports IPv4 senders) as the IPv4 endpoint it is; others unchanged. Peers
// are kept and compared in this form.
Endpoint Normalise(const Endpoint& e);

// "a.b.c.d:port" or "[v6]:port": the form ParseHostPort reads back.
std::string Text(const Endpoint& e);

inline std::ostream& operator<<(std::ostream& out, const Endpoint& e) {
  return out << Text(e);
}
inline std::ostream& operator<<(std::ostream& out, const Address& a) {
  return out << a.ToString();
}

}  // namespace ratem::net
