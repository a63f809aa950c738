#include "udp_route.h"

#include <stdexcept>

#include "net/codec.h"
#include "net/endpoint.h"
#include "node/modality_node.h"

namespace ratem::tools {

namespace asio = boost::asio;
using udp = asio::ip::udp;

UdpRoute ParseUdpRoute(asio::io_context& io, const std::string& text, const std::string& flag) {
  const auto fail = [&](const std::string& why) {
    throw std::invalid_argument("bad " + flag + " '" + text + "': " + why);
  };
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos)
    fail("expected MODALITY=HOST:PORT");
  UdpRoute r;
  r.modality = text.substr(0, eq);
  r.address = text.substr(eq + 1);
  if (!node::IsValidModalityName(r.modality)) {
    fail("modality '" + r.modality + "' is not a valid name (1..32 of [A-Za-z0-9_.-])");
  }
  const auto hp = net::ParseHostPort(r.address);
  if (!hp)
    fail("'" + r.address + "' is not HOST:PORT with port 1..65535");
  boost::system::error_code ec;
  const asio::ip::address a = asio::ip::make_address(hp->host, ec);
  if (!ec) {
    r.endpoint = udp::endpoint(a, hp->port);
    return r;
  }
  udp::resolver resolver(io);
  const auto results = resolver.resolve(hp->host, std::to_string(hp->port), ec);
  if (ec || results.empty()) {
    fail("cannot resolve '" + hp->host + "': " + (ec ? ec.message() : "no address"));
  }
  r.endpoint = results.begin()->endpoint();
  for (const auto& e : results) {
    if (e.endpoint().address().is_v4()) {
      r.endpoint = e.endpoint();
      break;
    }
  }
  return r;
}

std::uint64_t RandomInstance() {
  return net::NewInstance();
}

std::optional<net::Key> LoadKeyOption(const std::string& path) {
  if (path.empty())
    return std::nullopt;
  return net::LoadKeyFile(path);
}

}  // namespace ratem::tools
