#include "feeder.h"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <utility>

#include "net/datagram_log.h"
#include "net/fragments.h"
#include "ratem.pb.h"
#include "tool_main.h"
#include "udp_route.h"

namespace ratem::tools {

namespace asio = boost::asio;

namespace {

// `seconds` with one decimal.
std::string Seconds(double seconds) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f s", seconds);
  return buf;
}

}  // namespace

FeedRoute ParseFeedRoute(asio::io_context& io, const std::string& text) {
  try {
    const UdpRoute u = ParseUdpRoute(io, text);
    FeedRoute r;
    r.modality = u.modality;
    r.address = u.address;
    r.endpoint = u.endpoint;
    return r;
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

FeedItems FromEvents(const EventStream& s) {
  FeedItems items{s.modalities, {}};
  for (const TimedEvent& e : s.events)
    items.events.push_back({e.t, e.modality, e.event, {}, std::nullopt, std::nullopt});
  return items;
}

FeedItems FromSamples(const SampleStream& s) {
  FeedItems items{s.modalities, {}};
  for (const TimedSample& x : s.samples) {
    if (static_cast<std::size_t>(x.values.size()) > net::kMaxScanValues) {
      throw UsageError("a sample of " + std::to_string(x.values.size()) + " values: at most " +
                       std::to_string(net::kMaxScanValues) + " go to a sensor port");
    }
    FeedItem item{x.t, x.modality, 0, {}, std::nullopt, std::nullopt};
    const auto g = s.geometry.find(s.modalities[x.modality]);
    if (g != s.geometry.end())
      item.geometry = g->second;
    for (Eigen::Index i = 0; i < x.values.size(); ++i) {
      item.values.push_back(static_cast<float>(x.values[i]));
    }
    items.events.push_back(std::move(item));
  }
  return items;
}

FeedItems FromLog(asio::io_context& io, const std::string& path, const net::Key* key,
                  bool allow_truncated, std::vector<FeedRoute>& routes) {
  net::LogReader log(path);
  FeedItems items;
  for (const wire::LogTap& tap : log.header().taps()) {
    const bool routed = std::any_of(routes.begin(), routes.end(), [&](const FeedRoute& r) {
      return r.modality == tap.modality();
    });
    if (!routed)
      routes.push_back(ParseFeedRoute(io, tap.modality() + "=" + tap.forward()));
  }
  std::map<std::string, std::uint32_t> index;
  std::uint64_t undecodable = 0;
  std::string first_problem;
  // Fragmented samples, reassembled as the daemon would (and sent again as
  // fragments of this feeder's own).
  net::FragmentAssembler fragments;
  net::WholeSample whole;
  while (std::optional<wire::LogRecord> r = log.Next()) {
    if (r->direction() != wire::LOG_INPUT)
      continue;
    const auto& bytes = r->datagram();
    net::Decoded d =
        net::Decode(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), key);
    // A log recorded in front of a sensor port without a key holds plain
    // datagrams: with --key-file (for the sessions of the replay) they are
    // read as they are.
    if (key != nullptr && d.error == net::DecodeError::kBadMac)
      d = net::Decode(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    if (d.ok() && d.envelope.has_sample_fragment()) {
      std::string why;
      const auto verdict = fragments.Add(d.envelope.sender(), d.envelope.instance(),
                                         d.envelope.sample_fragment(), r->arrival_s(), whole, why);
      if (verdict == net::FragmentAssembler::Verdict::kPending)
        continue;
      if (verdict == net::FragmentAssembler::Verdict::kRefused) {
        if (undecodable++ == 0)
          first_problem = why;
        continue;
      }
      wire::SensorSample* s = d.envelope.mutable_sensor_sample();
      s->mutable_values()->Add(whole.values.begin(), whole.values.end());
      if (whole.t_s)
        s->set_t_s(*whole.t_s);
      if (whole.geometry)
        *s->mutable_geometry() = *whole.geometry;
    }
    if (!d.ok() || !(d.envelope.has_sensor_sample() || d.envelope.has_event_sample())) {
      if (d.error == net::DecodeError::kBadMac && key == nullptr) {
        throw UsageError(path +
                         " holds keyed inputs: give the key they were sent with (--key-file)");
      }
      if (undecodable++ == 0) {
        first_problem =
            d.ok() ? "not a sample" : std::string(net::DecodeErrorName(d.error)) + ": " + d.detail;
      }
      continue;
    }
    const auto [it, added] =
        index.emplace(r->modality(), static_cast<std::uint32_t>(items.modalities.size()));
    if (added)
      items.modalities.push_back(r->modality());
    FeedItem item;
    item.t = r->arrival_s();
    item.modality = it->second;
    if (d.envelope.has_event_sample()) {
      item.event = d.envelope.event_sample().event();
      if (d.envelope.event_sample().has_t_s())
        item.t_s = d.envelope.event_sample().t_s();
    } else {
      const wire::SensorSample& s = d.envelope.sensor_sample();
      item.values.assign(s.values().begin(), s.values().end());
      if (s.has_t_s())
        item.t_s = s.t_s();
      if (s.has_geometry()) {
        item.geometry = scan::Geometry{s.geometry().first_angle_rad(), s.geometry().increment_rad(),
                                       s.geometry().max_range_m()};
      }
    }
    items.events.push_back(std::move(item));
  }
  if (!log.problem().empty()) {
    if (!allow_truncated)
      throw std::runtime_error(log.problem() + " (--allow-truncated replays the records before)");
    std::cerr << "ratem-feed: warning: " << log.problem() << "; replaying the records before\n";
  }
  fragments.Expire(std::numeric_limits<double>::infinity());
  if (fragments.counters().samples_incomplete > 0) {
    std::cerr << "ratem-feed: " << path << ": skipped " << fragments.counters().samples_incomplete
              << " fragmented samples recorded incomplete\n";
  }
  if (undecodable > 0) {
    std::cerr << "ratem-feed: " << path << ": skipped " << undecodable
              << " recorded inputs that the daemon would have refused too (first: " << first_problem
              << ")\n";
  }
  return items;
}

Feeder::Feeder(asio::io_context& io, FeedItems stream, std::vector<FeedRoute> routes,
               bool skip_unrouted)
    : io_(io), stream_(std::move(stream)), routes_(std::move(routes)), instance_(RandomInstance()) {
  for (std::size_t i = 0; i < routes_.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (routes_[j].modality == routes_[i].modality) {
        throw UsageError("modality '" + routes_[i].modality + "' has more than one --to");
      }
    }
    routes_[i].destination = sender_.Add(routes_[i].endpoint, routes_[i].address);
  }
  route_of_.assign(stream_.modalities.size(), std::nullopt);
  for (std::size_t m = 0; m < stream_.modalities.size(); ++m) {
    for (std::size_t i = 0; i < routes_.size(); ++i) {
      if (routes_[i].modality == stream_.modalities[m])
        route_of_[m] = i;
    }
    if (!route_of_[m] && !skip_unrouted) {
      throw UsageError("modality '" + stream_.modalities[m] +
                       "' of the input file has no --to (add --to " + stream_.modalities[m] +
                       "=HOST:PORT, or --skip-unrouted)");
    }
  }
  for (const FeedRoute& r : routes_) {
    if (std::find(stream_.modalities.begin(), stream_.modalities.end(), r.modality) ==
        stream_.modalities.end()) {
      std::cerr << "ratem-feed: warning: modality '" << r.modality
                << "' of --to does not occur in the input file\n";
    }
  }
  if (!stream_.events.empty()) {
    const double first = stream_.events.front().t;
    const double span = stream_.events.back().t - first;
    const std::size_t n = stream_.events.size();
    // The next pass starts one mean interval after the last event.
    period_ = n > 1 && span > 0 ? span + span / static_cast<double>(n - 1) : span + 1.0;
  }
}

void Feeder::UseSessions(SessionKeys keys) {
  sender_name_ = keys.self.name;
  sender_.UseSessions(std::move(keys));
}

bool Feeder::Run(double speed, bool with_time, int passes,
                 const std::function<bool()>& interrupted) {
  if (stream_.events.empty())
    return true;
  if (std::none_of(route_of_.begin(), route_of_.end(), [](const auto& r) { return r; })) {
    passes = 1;  // nothing to send: one pass counts the skipped rows
  }
  const double first = stream_.events.front().t;
  sender_.Handshake(kHandshakeWait);
  start_ = Clock::now();
  Clock::time_point next_progress = start_ + kProgressEvery;
  for (int pass = 0; passes == 0 || pass < passes; ++pass) {
    const double offset = period_ * static_cast<double>(pass);
    for (const FeedItem& ev : stream_.events) {
      const std::optional<std::size_t> route = route_of_[ev.modality];
      if (!route) {
        ++skipped_;
        continue;
      }
      const double due_s = (ev.t - first + offset) / speed;
      const Clock::time_point due = start_ + std::chrono::duration_cast<Clock::duration>(
                                                 std::chrono::duration<double>(due_s));
      for (;;) {
        if (interrupted()) {
          end_ = Clock::now();
          return false;
        }
        sender_.Service();
        const Clock::time_point now = Clock::now();
        if (now >= next_progress) {
          Progress(now);
          next_progress += kProgressEvery;
        }
        if (now >= due)
          break;
        std::this_thread::sleep_until(std::min({due, next_progress, now + kSleepSlice}));
      }
      Send(routes_[*route], ev,
           ev.t_s      ? ev.t_s
           : with_time ? std::optional<double>(ev.t + offset)
                       : std::nullopt);
    }
  }
  end_ = Clock::now();
  return true;
}

std::string Feeder::Summary(const char* verb) const {
  std::ostringstream o;
  o << "ratem-feed: " << verb << " ";
  for (std::size_t i = 0; i < routes_.size(); ++i) {
    o << (i > 0 ? ", " : "") << routes_[i].modality << " " << routes_[i].sent;
  }
  o << " events";
  if (skipped_ > 0)
    o << ", skipped " << skipped_ << " unrouted";
  if (sender_.send_errors() > 0)
    o << ", " << sender_.send_errors() << " send errors";
  o << sender_.SessionSummary();
  o << " in " << Seconds(std::chrono::duration<double>(end_ - start_).count());
  return o.str();
}

void Feeder::Progress(Clock::time_point now) const {
  std::uint64_t sent = 0;
  for (const FeedRoute& r : routes_)
    sent += r.sent;
  std::cerr << "ratem-feed: " << Seconds(std::chrono::duration<double>(now - start_).count())
            << ", sent " << sent << " events\n";
}

void Feeder::Send(FeedRoute& route, const FeedItem& ev, std::optional<double> t_s) {
  std::vector<wire::Envelope> envelopes;
  if (ev.values.empty()) {
    wire::EventSample* s = envelopes.emplace_back().mutable_event_sample();
    s->set_event(ev.event);
    if (t_s)
      s->set_t_s(*t_s);
  } else {
    std::optional<wire::ScanGeometry> g;
    if (ev.geometry) {
      g.emplace();
      g->set_first_angle_rad(ev.geometry->first_angle_rad);
      g->set_increment_rad(ev.geometry->increment_rad);
      g->set_max_range_m(ev.geometry->max_range_m);
    }
    envelopes = net::SplitSample(ev.values, t_s, g ? &*g : nullptr, ++samples_split_);
  }
  bool sent = true;
  for (wire::Envelope& e : envelopes) {
    e.set_sender(sender_name_);
    e.set_instance(instance_);
    e.set_sequence(sender_.NextSequence(route.destination));
    sent = sender_.Send(route.destination, net::Encode(e, nullptr)) && sent;
  }
  if (sent)
    ++route.sent;
}

}  // namespace ratem::tools
