#include "net/udp_transport.h"

#include <sys/socket.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace ratem::net {

namespace asio = boost::asio;
using udp = asio::ip::udp;

Time SteadyClock::Now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double SteadyClock::WallNow() const {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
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

void SendBatching::End() {
  if (depth_ > 0 && --depth_ == 0) {
    for (UdpTransport* t : transports_)
      t->FlushSends();
  }
}

void SendBatching::Add(UdpTransport* t) {
  transports_.push_back(t);
}

void SendBatching::Remove(UdpTransport* t) {
  std::erase(transports_, t);
}

UdpTransport::UdpTransport(asio::io_context& io, const Clock& clock, const Options& options)
    : socket_(io), clock_(clock), options_(options) {
  if (options_.batch == 0 || options_.slot_bytes == 0)
    throw std::invalid_argument("UdpTransport: batch and slot_bytes must be positive");
  if (options_.sends != nullptr) {
    if (options_.send_batch == 0)
      throw std::invalid_argument("UdpTransport: send_batch must be positive");
    const std::size_t n = options_.send_batch;
    send_buffers_.assign(n * kMaxSendBytes, 0);
    send_headers_.assign(n, mmsghdr{});
    send_vectors_.assign(n, iovec{});
    send_addresses_.assign(n, sockaddr_storage{});
    options_.sends->Add(this);
  }
}

UdpTransport::~UdpTransport() {
  if (options_.sends != nullptr)
    options_.sends->Remove(this);
}

void UdpTransport::FlushSends() {
  std::size_t done = 0;
  while (done < gathered_ && socket_.is_open()) {
    const int n = ::sendmmsg(socket_.native_handle(), send_headers_.data() + done,
                             static_cast<unsigned>(gathered_ - done), 0);
    ++send_calls_;
    if (n < 0) {
      if (errno == EINTR)
        continue;
      // The first datagram left is refused (e.g. no route): skip it, go on.
      ++gathered_failed_;
      ++done;
      continue;
    }
    gathered_sent_ += static_cast<std::uint64_t>(n);
    done += static_cast<std::size_t>(n);
  }
  gathered_ = 0;
}

void UdpTransport::AfterOpen() {
  // Arrivals dated by the kernel; without it they are dated when read.
  const int on = 1;
  ::setsockopt(socket_.native_handle(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
  if (options_.receive_buffer > 0) {
    ::setsockopt(socket_.native_handle(), SOL_SOCKET, SO_RCVBUF, &options_.receive_buffer,
                 sizeof options_.receive_buffer);
  }
  socket_.non_blocking(true);
  const std::size_t n = options_.batch;
  buffers_.assign(n * options_.slot_bytes, 0);
  headers_.assign(n, mmsghdr{});
  vectors_.assign(n, iovec{});
  addresses_.assign(n, sockaddr_storage{});
  controls_.assign(n, {});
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
  AfterOpen();
}

void UdpTransport::Open(bool v6, const std::string& what) {
  boost::system::error_code ec;
  socket_.open(v6 ? udp::v6() : udp::v4(), ec);
  if (!ec && v6)
    socket_.set_option(asio::ip::v6_only(false), ec);
  if (ec)
    throw std::runtime_error(what + ": " + ec.message());
  v6_ = v6;
  AfterOpen();
}

int UdpTransport::receive_buffer() const {
  int size = 0;
  socklen_t len = sizeof size;
  if (!socket_.is_open() ||
      ::getsockopt(const_cast<asio::ip::udp::socket&>(socket_).native_handle(), SOL_SOCKET,
                   SO_RCVBUF, &size, &len) != 0)
    return 0;
  return size;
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
  if (options_.sends != nullptr && options_.sends->active() && bytes.size() <= kMaxSendBytes) {
    if (gathered_ == options_.send_batch)
      FlushSends();
    const std::size_t k = gathered_++;
    std::uint8_t* slot = send_buffers_.data() + k * kMaxSendBytes;
    std::memcpy(slot, bytes.data(), bytes.size());
    send_vectors_[k] = iovec{slot, bytes.size()};
    std::memcpy(&send_addresses_[k], to.data(), to.size());
    msghdr& h = send_headers_[k].msg_hdr;
    h = msghdr{};
    h.msg_name = &send_addresses_[k];
    h.msg_namelen = static_cast<socklen_t>(to.size());
    h.msg_iov = &send_vectors_[k];
    h.msg_iovlen = 1;
    return true;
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
  Wait();
}

void UdpTransport::Wait() {
  socket_.async_wait(udp::socket::wait_read, [this](const boost::system::error_code& ec) {
    if (ec == asio::error::operation_aborted || closed_)
      return;
    if (ReadBatch()) {
      // The socket has more: the loop's other work first, then the next
      // batch (posted behind what is ready now).
      asio::post(socket_.get_executor(), [this] {
        if (!closed_)
          Wait();
      });
      return;
    }
    if (!closed_)
      Wait();
  });
}

bool UdpTransport::ReadBatch() {
  const std::size_t n = options_.batch;
  for (std::size_t k = 0; k < n; ++k) {
    vectors_[k] = iovec{buffers_.data() + k * options_.slot_bytes, options_.slot_bytes};
    msghdr& h = headers_[k].msg_hdr;
    h = msghdr{};
    h.msg_name = &addresses_[k];
    h.msg_namelen = sizeof(sockaddr_storage);
    h.msg_iov = &vectors_[k];
    h.msg_iovlen = 1;
    h.msg_control = controls_[k].data();
    h.msg_controllen = controls_[k].size();
    headers_[k].msg_len = 0;
  }
  // MSG_TRUNC: msg_len is the datagram's real size even when it was cut.
  const int got = ::recvmmsg(socket_.native_handle(), headers_.data(), static_cast<unsigned>(n),
                             MSG_DONTWAIT | MSG_TRUNC, nullptr);
  if (got <= 0)
    return false;  // EAGAIN (another reader was first), or an error the next wait reports
  ++batches_;
  // The kernel's stamps are on CLOCK_REALTIME: each is moved onto `clock_`
  // by its age now. A stamp in the future or more than a minute old (the
  // wall clock was stepped) is not trusted.
  const Time now = clock_.Now();
  timespec wall{};
  ::clock_gettime(CLOCK_REALTIME, &wall);
  const double wall_now =
      static_cast<double>(wall.tv_sec) + 1e-9 * static_cast<double>(wall.tv_nsec);
  // The sends the handlers make go out together at the end of the batch,
  // even when a handler throws.
  struct Gather {
    SendBatching* sends;
    explicit Gather(SendBatching* s) : sends(s) {
      if (sends != nullptr)
        sends->Begin();
    }
    ~Gather() {
      if (sends != nullptr)
        sends->End();
    }
    Gather(const Gather&) = delete;
    Gather& operator=(const Gather&) = delete;
  } gather(options_.sends);
  for (int k = 0; k < got && !closed_; ++k) {
    const msghdr& h = headers_[static_cast<std::size_t>(k)].msg_hdr;
    Time arrival = now;
    bool stamped = false;
    for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr;
         c = CMSG_NXTHDR(const_cast<msghdr*>(&h), c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec t{};
        std::memcpy(&t, CMSG_DATA(c), sizeof t);
        const double age =
            wall_now - (static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec));
        if (age >= 0.0 && age < 60.0) {
          arrival = now - age;
          stamped = true;
        }
      }
    }
    ++(stamped ? stamps_.kernel : stamps_.fallback);
    udp::endpoint from;
    const auto length = std::min<std::size_t>(h.msg_namelen, from.capacity());
    std::memcpy(from.data(), h.msg_name, length);
    from.resize(length);
    const std::size_t size = headers_[static_cast<std::size_t>(k)].msg_len;
    const std::uint8_t* bytes = buffers_.data() + static_cast<std::size_t>(k) * options_.slot_bytes;
    handler_(Datagram{FromAsio(from), {bytes, std::min(size, options_.slot_bytes)}, arrival, size});
  }
  if (got == static_cast<int>(n))
    ++full_batches_;
  return got == static_cast<int>(n);
}

void UdpTransport::Close() {
  closed_ = true;
  boost::system::error_code ec;
  socket_.close(ec);
}

}  // namespace ratem::net
