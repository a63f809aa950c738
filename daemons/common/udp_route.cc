#include "udp_route.h"

#include <stdexcept>

#include "common/names.h"
#include "net/codec.h"
#include "net/endpoint.h"

namespace ratem::tools {

namespace asio = boost::asio;
using udp = asio::ip::udp;

namespace {

// HOST:PORT resolved as ResolveHostPort says; `fail(why)`, which throws,
// when it cannot be.
template <typename Fail>
udp::endpoint Resolve(asio::io_context& io, const std::string& text, const Fail& fail) {
  const auto hp = net::ParseHostPort(text);
  if (!hp)
    fail("'" + text + "' is not HOST:PORT with port 1..65535");
  boost::system::error_code ec;
  const asio::ip::address a = asio::ip::make_address(hp->host, ec);
  if (!ec)
    return udp::endpoint(a, hp->port);
  udp::resolver resolver(io);
  const auto results = resolver.resolve(hp->host, std::to_string(hp->port), ec);
  if (ec || results.empty())
    fail("cannot resolve '" + hp->host + "': " + (ec ? ec.message() : "no address"));
  for (const auto& e : results) {
    if (e.endpoint().address().is_v4())
      return e.endpoint();
  }
  return results.begin()->endpoint();
}

// Throws std::invalid_argument "bad FLAG 'TEXT': WHY".
struct Failing {
  const std::string& flag;
  const std::string& text;
  [[noreturn]] void operator()(const std::string& why) const {
    throw std::invalid_argument("bad " + flag + " '" + text + "': " + why);
  }
};

}  // namespace

udp::endpoint ResolveHostPort(asio::io_context& io, const std::string& text,
                              const std::string& flag) {
  return Resolve(io, text, Failing{flag, text});
}

UdpRoute ParseUdpRoute(asio::io_context& io, const std::string& text, const std::string& flag) {
  const Failing fail{flag, text};
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos)
    fail("expected MODALITY=HOST:PORT");
  UdpRoute r;
  r.modality = text.substr(0, eq);
  r.address = text.substr(eq + 1);
  if (!IsValidModalityName(r.modality))
    fail("modality '" + r.modality + "' is not a valid name (1..32 of [A-Za-z0-9_.-])");
  r.endpoint = Resolve(io, r.address, fail);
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
