#pragma once

// What ratem-feed sends: inputs of any number of modalities in time order
// (from an events file, raw samples or a ratem-record log), played to the
// sensor ports of ratemd daemons on the inputs' own schedule.
// Its messages (standard error, exceptions) are ratem-feed's: they name its
// flags.

#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/samples.h"
#include "datagram_sender.h"
#include "net/codec.h"
#include "scan/geometry.h"
#include "session_keys.h"

namespace ratem::tools {

// Where the inputs of one modality go.
struct FeedRoute {
  std::string modality;
  std::string address;  // HOST:PORT as given
  boost::asio::ip::udp::endpoint endpoint;
  std::size_t destination = 0;  // in the Feeder's sender
  std::uint64_t sent = 0;
};

// Parses "MODALITY=HOST:PORT" (ParseUdpRoute); throws UsageError.
FeedRoute ParseFeedRoute(boost::asio::io_context& io, const std::string& text);

// One input to send: an event, or a raw sample when `values` is not empty.
struct FeedItem {
  double t = 0.0;
  std::uint32_t modality = 0;
  std::int64_t event = 0;
  std::vector<float> values;
  std::optional<double> t_s;               // a replayed input's own t_s, sent as it was
  std::optional<scan::Geometry> geometry;  // a range scan's beam geometry, sent with it
};

// Inputs of any number of modalities, in time order.
struct FeedItems {
  std::vector<std::string> modalities;
  std::vector<FeedItem> events;
};

FeedItems FromEvents(const EventStream& s);

// Throws UsageError for a sample of more than net::kMaxScanValues values.
FeedItems FromSamples(const SampleStream& s);

// The inputs of a datagram log (ratem-record), at their arrival times, each
// with its own t_s if it had one; `routes` gains the tapped daemon of each
// modality that has no route yet. Inputs the daemon would refuse are skipped
// and counted on standard error. Throws std::runtime_error for a log that
// cannot be read, or ends early unless `allow_truncated`; UsageError for
// keyed inputs without a key.
FeedItems FromLog(boost::asio::io_context& io, const std::string& path, const net::Key* key,
                  bool allow_truncated, std::vector<FeedRoute>& routes);

// Sends the inputs of a stream to the routes of their modalities on schedule.
class Feeder {
 public:
  // Routes every modality of `stream` that has a route; throws UsageError for
  // a modality with two routes, or for a modality of the stream without one
  // unless `skip_unrouted`. Warns on standard error of a route whose modality
  // the stream lacks.
  Feeder(boost::asio::io_context& io, FeedItems stream, std::vector<FeedRoute> routes,
         bool skip_unrouted);

  // Every datagram goes sealed in a session under `keys`, sent as its name.
  void UseSessions(SessionKeys keys);

  // Plays the stream `passes` times (0: until interrupted), its times divided
  // by `speed`; with `with_time`, each sample carries the file's time (plus
  // the pass offset) as t_s, unless it has its own. A pass starts one mean
  // interval of the stream after the last input of the one before.
  // `interrupted`, asked while waiting for the next input, stops it. Progress
  // goes to standard error every 10 s. Returns false if interrupted.
  bool Run(double speed, bool with_time, int passes, const std::function<bool()>& interrupted);

  // After the last send: sends what waits for a handshake, and waits for the
  // kernel's refusals (DatagramSender::Finish).
  void Finish() { sender_.Finish(); }

  // After the last send: names each destination where nothing listened at
  // some time, or no handshake was answered (DatagramSender::CheckReached);
  // false when nothing listened at the end, or nothing answered.
  bool CheckReached() { return sender_.CheckReached(std::cerr); }

  // One line: "ratem-feed: VERB", sent per modality, skipped, send errors,
  // the datagrams sealed and not, and the time the sending took.
  std::string Summary(const char* verb) const;

  // The routes, with what each sent.
  const std::vector<FeedRoute>& routes() const { return routes_; }

 private:
  using Clock = std::chrono::steady_clock;
  static constexpr std::chrono::seconds kProgressEvery{10};
  static constexpr std::chrono::milliseconds kSleepSlice{200};

  void Progress(Clock::time_point now) const;
  void Send(FeedRoute& route, const FeedItem& ev, std::optional<double> t_s);

  boost::asio::io_context& io_;
  FeedItems stream_;
  std::vector<FeedRoute> routes_;
  DatagramSender sender_{io_, "ratem-feed"};
  std::vector<std::optional<std::size_t>> route_of_;  // per modality of the stream
  std::uint64_t samples_split_ = 0;  // SampleFragment.sample of the last sample split
  const std::uint64_t instance_;
  std::string sender_name_ = "ratem-feed";  // Envelope.sender
  double period_ = 0.0;                     // seconds of file time between the starts of two passes
  Clock::time_point start_ = Clock::now();
  Clock::time_point end_ = Clock::now();
  std::uint64_t skipped_ = 0;
};

}  // namespace ratem::tools
