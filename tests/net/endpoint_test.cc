#include "net/endpoint.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace ratem::net {
namespace {

TEST(EndpointTest, ParsesPrintsAndNormalisesAsAsioDid) {
  EXPECT_EQ(Text(*ParseEndpoint("127.0.0.1:7500")), "127.0.0.1:7500");
  EXPECT_EQ(Text(*ParseEndpoint("localhost:7500")), "127.0.0.1:7500");
  EXPECT_EQ(Text(*ParseEndpoint("[::1]:7500")), "[::1]:7500");
  EXPECT_EQ(Text(*ParseEndpoint("[2001:db8:0:0::1]:1")), "[2001:db8::1]:1");
  EXPECT_EQ(Text(*ParseEndpoint("[fe80::1%7]:1")), "[fe80::1%7]:1");
  EXPECT_FALSE(ParseEndpoint("robot.local:7500"));
  EXPECT_FALSE(ParseEndpoint("127.0.0.1"));
  EXPECT_FALSE(ParseEndpoint("1.2.3:7500"));
  EXPECT_TRUE(ParseEndpoint("[::]:7500")->address.is_unspecified());
  EXPECT_TRUE(MakeAddress("127.1.2.3")->is_loopback());
  EXPECT_FALSE(MakeAddress("::ffff:127.0.0.1")->is_loopback());
  EXPECT_TRUE(MakeAddress("239.255.0.1")->is_multicast());
  const Endpoint mapped = *ParseEndpoint("[::ffff:127.0.0.1]:7000");
  EXPECT_EQ(Text(mapped), "[::ffff:127.0.0.1]:7000");
  EXPECT_EQ(Normalise(mapped), *ParseEndpoint("127.0.0.1:7000"));
  EXPECT_LT(*ParseEndpoint("127.0.0.1:1"), *ParseEndpoint("127.0.0.1:2"));
}

TEST(EndpointTest, ParseHostPortSplitsAtTheLastColon) {
  const auto ok = [](std::string_view text, const std::string& host, std::uint16_t port) {
    const std::optional<HostPort> hp = ParseHostPort(text);
    ASSERT_TRUE(hp.has_value()) << text;
    EXPECT_EQ(hp->host, host) << text;
    EXPECT_EQ(hp->port, port) << text;
  };
  ok("127.0.0.1:7100", "127.0.0.1", 7100);
  ok("localhost:1", "localhost", 1);
  ok("host.example.org:65535", "host.example.org", 65535);
  ok("[::1]:7000", "::1", 7000);
  ok("[fe80::1%eth0]:9", "fe80::1%eth0", 9);
  ok("h:007", "h", 7);
  for (const std::string_view bad :
       {"",         ":",          "host",       "host:",       ":7100",
        "host:0",   "host:65536", "host:99999", "host:123456", "host:-1",
        "host:+1",  "host:12a",   "host:1 ",    " host:1",     "ho st:1",
        "host\t:1", "::1:7000",   "[::1:7000",  "[]:7000",     "[[::1]]:7000",
        "a:b:7000"}) {
    EXPECT_FALSE(ParseHostPort(bad).has_value()) << "'" << bad << "'";
  }
}

}  // namespace
}  // namespace ratem::net
