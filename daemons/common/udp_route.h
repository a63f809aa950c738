#pragma once

#include <boost/asio.hpp>
#include <cstdint>
#include <optional>
#include <string>

#include "net/codec.h"

namespace ratem::tools {

// Resolves "HOST:PORT", HOST a numeric address or a name (the first IPv4
// address of a name, else its first address). Throws std::invalid_argument
// "bad FLAG 'TEXT': ..." saying whether TEXT is not HOST:PORT (port 1..65535)
// or HOST does not resolve.
boost::asio::ip::udp::endpoint ResolveHostPort(boost::asio::io_context& io, const std::string& text,
                                               const std::string& flag);

// Where the inputs of one modality go: "MODALITY=HOST:PORT" resolved.
struct UdpRoute {
  std::string modality;
  std::string address;  // HOST:PORT as given
  boost::asio::ip::udp::endpoint endpoint;
};

// Parses "MODALITY=HOST:PORT" (the modality a valid name) and resolves
// HOST:PORT (ResolveHostPort). Throws std::invalid_argument naming `flag` and the argument.
UdpRoute ParseUdpRoute(boost::asio::io_context& io, const std::string& text,
                       const std::string& flag = "--to");

// The instance id of this run of a tool (net::NewInstance: later runs have
// larger ids).
std::uint64_t RandomInstance();

// The key of a --key-file option: nullopt for an empty path; throws
// std::runtime_error naming the file when it is unusable (net::LoadKeyFile).
std::optional<net::Key> LoadKeyOption(const std::string& path);

}  // namespace ratem::tools
