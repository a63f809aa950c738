#pragma once

#include <boost/asio.hpp>
#include <cstdint>
#include <string>

namespace ratem::tools {

// Where the inputs of one modality go: "MODALITY=HOST:PORT" resolved.
struct UdpRoute {
  std::string modality;
  std::string address;  // HOST:PORT as given
  boost::asio::ip::udp::endpoint endpoint;
};

// Parses "MODALITY=HOST:PORT" (the modality a valid name) and resolves HOST,
// preferring IPv4. Throws std::invalid_argument naming the argument.
UdpRoute ParseUdpRoute(boost::asio::io_context& io, const std::string& text);

// A random 64-bit instance id for this run of a tool.
std::uint64_t RandomInstance();

}  // namespace ratem::tools
