#pragma once

// Membership moved to libratem/net (net/peers.h, net/endpoint.h): pure code
// that runs over any net::Transport. The daemon's names for it stay.

#include <boost/asio/ip/address.hpp>

#include "net/endpoint.h"
#include "net/peers.h"

namespace ratem::daemon {

using net::Admission;
using net::Arrival;
using net::Candidate;
using net::Endpoint;
using net::InputSenders;
using net::LatencyStats;
using net::LogLimit;
using net::Normalise;
using net::Peer;
using net::PeerLimits;
using net::PeerTable;
using net::RateLimiter;
using net::ReplayWindow;
using net::SampleClock;
using net::Text;

}  // namespace ratem::daemon
