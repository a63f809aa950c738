// ratem-ros's ResultLink over real UDP on loopback: results are decoded and
// counted, garbage is refused, and the table of senders it keeps for the
// loss count stays bounded however many instances send.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "harness.h"
#include "link.h"
#include "net/codec.h"
#include "raw_peer.h"

namespace ratem::testing {
namespace {

TEST(ResultLinkTest, ResultsAreCountedGarbageRefusedAndSendersBounded) {
  const int port = FreeUdpPort();
  rosbridge::ResultLink link("127.0.0.1:" + std::to_string(port), "");
  const std::size_t senders = rosbridge::ResultLink::kMaxSenders + 6;
  for (std::size_t i = 0; i < senders; ++i) {
    RawPeer daemon("laser", 1000 + i);  // another instance each time
    wire::Envelope e = daemon.Envelope();
    e.mutable_result()->set_event(static_cast<std::int64_t>(i));
    daemon.Send(port, e);
    const auto r = link.Receive(std::chrono::milliseconds(1000));
    ASSERT_TRUE(r) << i;
    EXPECT_EQ(r->event, static_cast<std::int64_t>(i));
  }
  RawPeer garbage("x", 1);
  garbage.SendBytes(port, {0x01, 0x02, 0x03});
  EXPECT_FALSE(link.Receive(std::chrono::milliseconds(1000)));
  const rosbridge::ResultLink::Counters c = link.counters();
  EXPECT_EQ(c.results, senders);
  EXPECT_EQ(c.refused, 1u);
  EXPECT_EQ(c.lost, 0u);
  EXPECT_EQ(c.senders_forgotten, senders - rosbridge::ResultLink::kMaxSenders);
}

}  // namespace
}  // namespace ratem::testing
