#pragma once

// What ratem-record does: stands in front of daemons' sensor ports (taps,
// which record what arrives and forward it unchanged) and at the addresses
// their results go to (outputs, which record), writing every datagram as it
// came, with its wall-clock arrival time, into one datagram log
// (libratem/net/datagram_log.h).

#include <array>
#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "net/codec.h"
#include "net/datagram_log.h"
#include "ratem.pb.h"

namespace ratem::tools {

// One socket that records what arrives, and for a tap forwards it.
struct RecordPort {
  std::string modality;
  wire::LogDirection direction = wire::LOG_INPUT;
  std::string listen_text;
  std::string forward_text;
  std::optional<boost::asio::ip::udp::endpoint> forward;
  std::unique_ptr<boost::asio::ip::udp::socket> socket;
  std::unique_ptr<boost::asio::ip::udp::socket> sender;  // to `forward`
  boost::asio::ip::udp::endpoint from;
  // One more byte than a datagram may have, so that an oversized one is seen.
  std::array<std::uint8_t, net::kMaxDatagram + 1> buffer{};
  std::uint64_t received = 0;
  std::uint64_t forwarded = 0;
  std::uint64_t forward_errors = 0;
};

// "MODALITY=LISTEN,FORWARD" of --tap: a port listening at LISTEN that
// forwards to FORWARD. Throws UsageError for a malformed argument,
// std::runtime_error when LISTEN cannot be bound.
RecordPort ParseTap(boost::asio::io_context& io, const std::string& text);

// "MODALITY=LISTEN" of --output. Throws as ParseTap.
RecordPort ParseOutput(boost::asio::io_context& io, const std::string& text);

// Records what its ports receive into `log` while `io` runs: each datagram
// as it came (nothing is parsed), forwarded after for a tap. Flushes the log
// once a second (a progress line on standard error every ten); at
// `max_bytes` of records it stops recording, counts what it could not record
// and goes on forwarding, as it does when the log cannot be written.
class Recorder {
 public:
  // `duration_s` > 0: stops `io` that many seconds after Start.
  Recorder(boost::asio::io_context& io, std::vector<RecordPort> ports, net::LogWriter& log,
           std::uint64_t max_bytes, double duration_s);

  void Start();

  // Inputs and outputs received, records and bytes, failed forwards, and the
  // datagrams not recorded.
  std::string Summary() const;

  // Datagrams not recorded for want of room.
  std::uint64_t not_recorded() const { return not_recorded_; }
  // Why the log could not be written; empty if it could.
  const std::string& failure() const { return failure_; }
  const std::vector<RecordPort>& ports() const { return ports_; }

 private:
  static constexpr std::chrono::seconds kFlushEvery{1};
  static constexpr int kProgressEvery = 10;  // flushes

  void Receive(RecordPort& p);
  void OnDatagram(RecordPort& p, std::size_t n);
  void Record(const RecordPort& p, std::size_t n);
  void OnFlushTimer();

  boost::asio::io_context& io_;
  std::vector<RecordPort> ports_;
  net::LogWriter& log_;
  std::uint64_t max_bytes_;
  double duration_s_;
  boost::asio::steady_timer flush_timer_;
  boost::asio::steady_timer end_timer_;
  std::uint64_t not_recorded_ = 0;
  std::uint64_t flushes_ = 0;
  std::string failure_;
};

}  // namespace ratem::tools
