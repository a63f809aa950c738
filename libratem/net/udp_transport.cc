#include "net/udp_transport.h"

#include <chrono>
#include <stdexcept>

namespace ratem::net {

namespace asio = boost::asio;
using udp = asio::ip::udp;

Time SteadyClock::Now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

udp::endpoint ToAsio(const Endpoint& e) {
  const Address& a = e.address;
  if (a.is_v4())
    return {asio::ip::address_v4(a.v4_bytes()), e.port};
  return {asio::ip::address_v6(a.bytes, a.scope), e.port};
}

Endpoint FromAsio(const udp::endpoint& e) {
  return {Address(e.address()), e.port()};
}

void UdpTransport::Bind(const Endpoint& at, const std::string& what, bool reuse_address) {
  boost::system::error_code ec;
  const udp::endpoint to = ToAsio(at);
  socket_.open(to.protocol(), ec);
  if (!ec && at.address.is_v6()) {
    // "[::]" takes IPv4 peers too (as ::ffff:a.b.c.d; Normalise).
    socket_.set_option(asio::ip::v6_only(false), ec);
  }
  if (!ec && reuse_address)
    socket_.set_option(udp::socket::reuse_address(true), ec);
  if (!ec)
    socket_.bind(to, ec);
  if (ec)
    throw std::runtime_error(what + ": cannot bind " + Text(at) + ": " + ec.message());
  // Whether it is dual-stack is known now, not looked up per datagram.
  v6_ = socket_.local_endpoint().address().is_v6();
}

void UdpTransport::Open(bool v6, const std::string& what) {
  boost::system::error_code ec;
  socket_.open(v6 ? udp::v6() : udp::v4(), ec);
  if (!ec && v6)
    socket_.set_option(asio::ip::v6_only(false), ec);
  if (ec)
    throw std::runtime_error(what + ": " + ec.message());
  v6_ = v6;
}

Endpoint UdpTransport::local() const {
  boost::system::error_code ec;
  const udp::endpoint e = socket_.local_endpoint(ec);
  return ec ? Endpoint() : FromAsio(e);
}

bool UdpTransport::Send(const Endpoint& raw, std::span<const std::uint8_t> bytes,
                        std::string* error) {
  // A dual-stack socket reaches IPv4 peers at their IPv4-mapped address.
  udp::endpoint to = ToAsio(raw);
  if (v6_ && to.address().is_v4()) {
    to = udp::endpoint(asio::ip::make_address_v6(asio::ip::v4_mapped, to.address().to_v4()),
                       to.port());
  }
  boost::system::error_code ec;
  socket_.send_to(asio::buffer(bytes.data(), bytes.size()), to, 0, ec);
  if (ec) {
    if (error != nullptr)
      *error = ec.message();
    return false;
  }
  return true;
}

void UdpTransport::Receive(Handler handler) {
  handler_ = std::move(handler);
  Next();
}

void UdpTransport::Next() {
  socket_.async_receive_from(
      asio::buffer(buffer_), from_, [this](const boost::system::error_code& ec, std::size_t n) {
        if (ec == asio::error::operation_aborted || closed_)
          return;
        if (!ec)
          handler_(Datagram{FromAsio(from_), {buffer_.data(), n}, clock_.Now()});
        if (!closed_)
          Next();
      });
}

void UdpTransport::Close() {
  closed_ = true;
  boost::system::error_code ec;
  socket_.close(ec);
}

}  // namespace ratem::net
