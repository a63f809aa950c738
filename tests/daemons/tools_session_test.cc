// The tools in sessions (libratem/net/session.h): ratem-feed and
// ratem-world seal their inputs for a sensor port, ratemctl listen takes the
// results a daemon seals for it. Real processes and UDP sockets on loopback;
// the daemon's side is net::Sessions in the test (session_peers.h).

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "harness.h"
#include "net/datagram_log.h"
#include "session_peers.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

// `ratemctl keygen --identity NAME` into `dir`: the secret file's path.
fs::path Keygen(const fs::path& dir, const std::string& name) {
  const fs::path file = dir / (name + ".key");
  const CommandResult r =
      RunCommand({Binary("ratemctl").string(), "keygen", "--identity", name, file.string()}, dir);
  EXPECT_EQ(r.code, 0) << r.out;
  return file;
}

std::string Pub(const fs::path& secret) {
  return secret.string() + ".pub";
}

// An events file of `n` events of modality A, 10 ms apart.
fs::path Events(const fs::path& dir, int n) {
  const fs::path file = dir / "events.csv";
  std::ofstream out(file);
  out << "t,modality,event\n";
  for (int i = 0; i < n; ++i)
    out << i * 0.01 << ",A," << i % 4 << "\n";
  return file;
}

// The daemon A's sensor port, accepting `feeders`.
std::unique_ptr<SessionPort> SensorPort(const fs::path& daemon_key,
                                        const std::vector<fs::path>& feeders) {
  std::vector<net::PublicIdentity> accepted;
  for (const fs::path& f : feeders)
    accepted.push_back(net::LoadPublicFile(Pub(f)));
  return std::make_unique<SessionPort>(net::LoadIdentityFile(daemon_key.string()), accepted,
                                       net::SessionRole::kSensor);
}

TEST(ToolSessionsTest, RatemFeedSealsEveryEventInASession) {
  TempDir dir;
  const fs::path daemon = Keygen(dir.path(), "A"), feeder = Keygen(dir.path(), "feeder1");
  auto port = SensorPort(daemon, {feeder});
  const fs::path events = Events(dir.path(), 100);
  const CommandResult fed = RunCommand(
      {Binary("ratem-feed").string(), "--events", events.string(), "--to", "A=" + port->address(),
       "--identity", feeder.string(), "--accept", Pub(daemon), "--speed", "10"},
      dir.path());
  ASSERT_TRUE(port->WaitOpened(100, milliseconds(2000)));
  const std::vector<SessionPort::Opened> got = port->opened();
  std::set<std::uint64_t> sequences;
  std::map<std::int64_t, int> per_event;
  for (const SessionPort::Opened& o : got) {
    EXPECT_EQ(o.name, "feeder1");
    EXPECT_EQ(o.envelope.sender(), "feeder1");  // the identity's name, not "ratem-feed"
    ASSERT_TRUE(o.envelope.has_event_sample());
    sequences.insert(o.envelope.sequence());
    ++per_event[o.envelope.event_sample().event()];
  }
  const net::SessionCounters c = port->counters();
  std::printf(
      "ratem-feed --identity: %zu of 100 events opened, %zu sequence numbers, handshakes "
      "answered %llu, completed %llu; plain datagrams %llu\n%s",
      got.size(), sequences.size(), static_cast<unsigned long long>(c.handshakes_answered),
      static_cast<unsigned long long>(c.handshakes_completed),
      static_cast<unsigned long long>(port->plain()), fed.out.c_str());
  EXPECT_EQ(fed.code, 0) << fed.out;
  EXPECT_EQ(got.size(), 100u);
  EXPECT_EQ(sequences.size(), 100u);
  EXPECT_EQ(per_event[0], 25);
  EXPECT_EQ(port->plain(), 0u);
  EXPECT_EQ(c.handshakes_answered, 1u);
  EXPECT_NE(fed.out.find("sent A 100 events, 100 datagrams sealed, 0 not sent"), std::string::npos)
      << fed.out;
}

// A feeder whose key the port does not take gets no answer: nothing opened,
// an error naming what to check, exit 1. One that does not accept the
// daemon's key refuses its answer, says so and fails too.
TEST(ToolSessionsTest, RatemFeedWithAKeyNotAcceptedSaysSoAndFails) {
  TempDir dir;
  const fs::path daemon = Keygen(dir.path(), "A"), feeder = Keygen(dir.path(), "feeder1"),
                 other = Keygen(dir.path(), "other");
  const fs::path events = Events(dir.path(), 20);
  {
    auto port = SensorPort(daemon, {other});
    const auto start = std::chrono::steady_clock::now();
    const CommandResult fed = RunCommand(
        {Binary("ratem-feed").string(), "--events", events.string(), "--to", "A=" + port->address(),
         "--identity", feeder.string(), "--accept", Pub(daemon), "--speed", "10"},
        dir.path());
    const double took =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const net::SessionCounters c = port->counters();
    std::printf("feeder key not accepted: exit %d after %.1f s, %zu opened, %llu refused\n%s",
                fed.code, took, port->opened().size(),
                static_cast<unsigned long long>(c.handshakes_refused), fed.out.c_str());
    EXPECT_EQ(fed.code, 1) << fed.out;
    EXPECT_TRUE(port->opened().empty());
    EXPECT_GE(c.handshakes_refused, 1u);
    EXPECT_NE(fed.out.find("ratem-feed: error: no handshake answer from " + port->address() +
                           ": is this tool's key (the .pub of --identity, or --key-file) "
                           "accepted there (input.sensor_keys / input.key_file)?"),
              std::string::npos)
        << fed.out;
    EXPECT_NE(fed.out.find("0 datagrams sealed, 20 not sent"), std::string::npos) << fed.out;
    EXPECT_LT(took, 8.0);
  }
  {
    auto port = SensorPort(daemon, {feeder});
    const CommandResult fed = RunCommand(
        {Binary("ratem-feed").string(), "--events", events.string(), "--to", "A=" + port->address(),
         "--identity", feeder.string(), "--accept", Pub(other), "--speed", "10"},
        dir.path());
    EXPECT_EQ(fed.code, 1) << fed.out;
    EXPECT_TRUE(port->opened().empty());
    EXPECT_NE(fed.out.find("is not accepted for the sensor port"), std::string::npos) << fed.out;
    EXPECT_NE(fed.out.find("is its .pub among --accept?"), std::string::npos) << fed.out;
  }
}

// Where nothing listens, a feeder in sessions says so as without them.
TEST(ToolSessionsTest, RatemFeedInSessionsSaysWhenNothingListens) {
  TempDir dir;
  const fs::path daemon = Keygen(dir.path(), "A"), feeder = Keygen(dir.path(), "feeder1");
  const std::string nowhere = "127.0.0.1:" + std::to_string(FreeUdpPort());
  const auto start = std::chrono::steady_clock::now();
  const CommandResult fed = RunCommand(
      {Binary("ratem-feed").string(), "--events", Events(dir.path(), 10).string(), "--to",
       "A=" + nowhere, "--identity", feeder.string(), "--accept", Pub(daemon), "--speed", "10"},
      dir.path());
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(fed.code, 1) << fed.out;
  EXPECT_NE(fed.out.find("ratem-feed: error: nothing listens on " + nowhere), std::string::npos)
      << fed.out;
  EXPECT_EQ(fed.out.find("no handshake answer"), std::string::npos) << fed.out;
  EXPECT_LT(took, 2.0) << fed.out;  // a refusal ends the waits
}

TEST(ToolSessionsTest, SessionFlagsThatCannotBeMeantAreUsageErrors) {
  TempDir dir;
  const fs::path daemon = Keygen(dir.path(), "A"), feeder = Keygen(dir.path(), "feeder1");
  const fs::path events = Events(dir.path(), 2);
  const fs::path key = dir.path() / "shared.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  const std::string to = "A=127.0.0.1:" + std::to_string(FreeUdpPort());
  const auto feed = [&](std::vector<std::string> extra) {
    std::vector<std::string> argv = {Binary("ratem-feed").string(), "--events", events.string(),
                                     "--to", to};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return RunCommand(argv, dir.path());
  };
  const auto world = [&](std::vector<std::string> extra) {
    std::vector<std::string> argv = {Binary("ratem-world").string(), "--duration", "1", "--to",
                                     "laser=127.0.0.1:9"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return RunCommand(argv, dir.path());
  };
  const auto listen = [&](std::vector<std::string> extra) {
    std::vector<std::string> argv = {Binary("ratemctl").string(), "listen",
                                     "127.0.0.1:" + std::to_string(FreeUdpPort()), "--timeout-ms",
                                     "100"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return RunCommand(argv, dir.path());
  };
  for (const auto& run : {std::function<CommandResult(std::vector<std::string>)>(feed),
                          std::function<CommandResult(std::vector<std::string>)>(world),
                          std::function<CommandResult(std::vector<std::string>)>(listen)}) {
    CommandResult r = run({"--identity", feeder.string()});
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("--identity needs --accept PUBFILE"), std::string::npos) << r.out;
    r = run({"--accept", Pub(daemon)});
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("--accept goes with --identity"), std::string::npos) << r.out;
    r = run({"--identity", feeder.string(), "--accept", Pub(daemon), "--key-file", key.string()});
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("--identity and --key-file are two ways to key the sessions"),
              std::string::npos)
        << r.out;
    // Files that cannot be used: a run-time failure, naming the file.
    r = run({"--identity", (dir.path() / "none.key").string(), "--accept", Pub(daemon)});
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("identity file " + (dir.path() / "none.key").string()), std::string::npos)
        << r.out;
    r = run({"--identity", feeder.string(), "--accept", feeder.string()});
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("public identity file " + feeder.string()), std::string::npos) << r.out;
  }
  // A secret identity readable by others is refused.
  const fs::path open = Keygen(dir.path(), "open");
  fs::permissions(open, fs::perms::others_read, fs::perm_options::add);
  const CommandResult r = feed({"--identity", open.string(), "--accept", Pub(daemon)});
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("identity file " + open.string()), std::string::npos) << r.out;
}

// ratem-world seals its samples too, the lidar's fragments among them, sent
// under its identity's name.
TEST(ToolSessionsTest, RatemWorldSealsItsSamples) {
  TempDir dir;
  const fs::path daemon = Keygen(dir.path(), "laser"), world = Keygen(dir.path(), "sim-world");
  auto port = SensorPort(daemon, {world});
  const CommandResult r =
      RunCommand({Binary("ratem-world").string(), "--duration", "10", "--speed", "20",
                  "--no-external", "--world.laser_beams=1081", "--to", "laser=" + port->address(),
                  "--identity", world.string(), "--accept", Pub(daemon)},
                 dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  std::this_thread::sleep_for(milliseconds(200));
  const std::vector<SessionPort::Opened> got = port->opened();
  std::size_t fragments = 0;
  for (const SessionPort::Opened& o : got) {
    EXPECT_EQ(o.name, "sim-world");
    EXPECT_EQ(o.envelope.sender(), "sim-world");
    fragments += o.envelope.has_sample_fragment() ? 1 : 0;
  }
  std::printf("ratem-world --identity: %zu datagrams opened (%zu fragments)\n%s", got.size(),
              fragments, r.out.c_str());
  EXPECT_GT(fragments, 0u);
  EXPECT_NE(r.out.find("; " + std::to_string(got.size()) + " datagrams sealed, 0 not sent"),
            std::string::npos)
      << r.out;
}

// ratem-feed --replay opens a log recorded with a MAC by --key-file and sends
// its inputs in sessions under --identity.
TEST(ToolSessionsTest, ReplayOfAKeyedLogGoesInSessions) {
  TempDir dir;
  const fs::path daemon = Keygen(dir.path(), "A"), feeder = Keygen(dir.path(), "feeder1");
  auto port = SensorPort(daemon, {feeder});
  const fs::path key = dir.path() / "shared.key";
  net::WriteNewKeyFile(key.string());
  const net::Key k = net::LoadKeyFile(key.string());
  const fs::path log = dir.path() / "keyed.rlog";
  {
    wire::LogHeader header;
    wire::LogTap* tap = header.add_taps();
    tap->set_modality("A");
    tap->set_listen("127.0.0.1:1");
    tap->set_forward(port->address());
    net::LogWriter writer(log.string(), header);
    for (int i = 0; i < 30; ++i) {
      wire::Envelope e;
      e.set_sender("recorded");
      e.set_instance(7);
      e.set_sequence(static_cast<std::uint64_t>(i + 1));
      e.mutable_event_sample()->set_event(i % 3);
      e.mutable_event_sample()->set_t_s(1000.0 + i);
      const std::vector<std::uint8_t> bytes = net::Encode(e, &k);
      wire::LogRecord r;
      r.set_arrival_s(1.7e9 + 0.01 * i);
      r.set_direction(wire::LOG_INPUT);
      r.set_modality("A");
      r.set_datagram(std::string(bytes.begin(), bytes.end()));
      writer.Append(r);
    }
    writer.Close();
  }
  // Without the log's key it cannot be opened: said, exit 2.
  CommandResult r = RunCommand({Binary("ratem-feed").string(), "--replay", log.string(),
                                "--identity", feeder.string(), "--accept", Pub(daemon)},
                               dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("holds keyed inputs"), std::string::npos) << r.out;
  r = RunCommand({Binary("ratem-feed").string(), "--replay", log.string(), "--key-file",
                  key.string(), "--identity", feeder.string(), "--accept", Pub(daemon)},
                 dir.path());
  EXPECT_EQ(r.code, 0) << r.out;
  ASSERT_TRUE(port->WaitOpened(30, milliseconds(2000))) << r.out;
  const std::vector<SessionPort::Opened> got = port->opened();
  EXPECT_EQ(got.size(), 30u);
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].envelope.sender(), "feeder1");
    EXPECT_EQ(got[i].envelope.event_sample().t_s(), 1000.0 + static_cast<double>(i));
  }
}

// `ratemctl listen` as the responder of a daemon's results: it prints each
// result sealed for it once (every datagram came twice), drops plain ones and
// one sent under another name than its session's, and says why nothing
// comes when its keys do not match.
TEST(ToolSessionsTest, ListenTakesSealedResultsOnceEach) {
  TempDir dir;
  const fs::path daemon = Keygen(dir.path(), "A"), listener = Keygen(dir.path(), "console");
  const int listen_port = FreeUdpPort();
  Process listen({Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(listen_port),
                  "--json", "--count", "20", "--timeout-ms", "5000", "--identity",
                  listener.string(), "--accept", Pub(daemon)},
                 dir.path() / "listen.jsonl");
  std::this_thread::sleep_for(milliseconds(200));  // bound
  SessionPort out(net::LoadIdentityFile(daemon.string()), {net::LoadPublicFile(Pub(listener))},
                  net::SessionRole::kResults);
  out.set_copies(2);
  const auto result = [](const std::string& sender, std::uint64_t sequence) {
    wire::Envelope e;
    e.set_sender(sender);
    e.set_instance(42);
    e.set_sequence(sequence);
    e.mutable_result()->set_event(static_cast<std::int64_t>(sequence % 4));
    e.mutable_result()->set_receptor(sequence);
    return e;
  };
  // A plain result and one under another name first: both dropped.
  const std::vector<std::uint8_t> plain = net::Encode(result("A", 100), nullptr);
  out.SendPlain(listen_port, plain);
  out.Send(listen_port, result("B", 101));
  for (std::uint64_t s = 1; s <= 20; ++s) {
    out.Send(listen_port, result("A", s));
    std::this_thread::sleep_for(milliseconds(5));
  }
  EXPECT_EQ(listen.Wait(milliseconds(5000)), 0) << listen.Log();
  std::istringstream lines(listen.Log());
  std::string line;
  std::vector<std::uint64_t> sequences;
  std::string said;
  while (std::getline(lines, line)) {
    if (line.rfind("{", 0) != 0) {
      said += line + "\n";
      continue;
    }
    const Json j = Json::parse(line);
    EXPECT_EQ(Str(j, "modality"), "A");
    sequences.push_back(static_cast<std::uint64_t>(Num(j, "sequence")));
  }
  std::printf("listen --identity: %zu results printed of 20 sent twice each\n%s", sequences.size(),
              said.c_str());
  ASSERT_EQ(sequences.size(), 20u) << listen.Log();
  for (std::size_t i = 0; i < sequences.size(); ++i)
    EXPECT_EQ(sequences[i], i + 1);
  EXPECT_NE(said.find("not sealed in a session"), std::string::npos) << said;
  EXPECT_NE(said.find("sent as \"B\" in a session of \"A\""), std::string::npos) << said;

  // The daemon's key not among --accept: its handshakes refused, said.
  const fs::path other = Keygen(dir.path(), "other");
  const int quiet_port = FreeUdpPort();
  Process refusing(
      {Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(quiet_port), "--count",
       "1", "--timeout-ms", "1500", "--identity", listener.string(), "--accept", Pub(other)},
      dir.path() / "refusing.txt");
  std::this_thread::sleep_for(milliseconds(200));
  out.Send(quiet_port, result("A", 1));
  EXPECT_EQ(refusing.Wait(milliseconds(5000)), 1) << refusing.Log();
  EXPECT_NE(refusing.Log().find("handshakes refused, said above: is the daemon's .pub among "
                                "--accept?"),
            std::string::npos)
      << refusing.Log();
  EXPECT_NE(refusing.Log().find("is not accepted on the results port"), std::string::npos)
      << refusing.Log();
  // A listener without keys says that the results come in sessions.
  const int plain_port = FreeUdpPort();
  Process plain_listen(
      {Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(plain_port), "--count",
       "1", "--timeout-ms", "1000"},
      dir.path() / "plain.txt");
  std::this_thread::sleep_for(milliseconds(200));
  out.Send(plain_port, result("A", 1));
  EXPECT_EQ(plain_listen.Wait(milliseconds(5000)), 1) << plain_listen.Log();
  EXPECT_NE(plain_listen.Log().find("the daemon's results come in sessions (give --identity with "
                                    "--accept, or its output.key_file)"),
            std::string::npos)
      << plain_listen.Log();
  // Nothing at all: the timeout says no handshake came.
  const CommandResult silent = RunCommand(
      {Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(FreeUdpPort()),
       "--timeout-ms", "200", "--identity", listener.string(), "--accept", Pub(daemon)},
      dir.path());
  EXPECT_EQ(silent.code, 1);
  EXPECT_NE(silent.out.find("no handshake came"), std::string::npos) << silent.out;
  // Sessions are with one address: no multicast group.
  const CommandResult group = RunCommand({Binary("ratemctl").string(), "listen", "239.255.0.1:7600",
                                          "--identity", listener.string(), "--accept", Pub(daemon)},
                                         dir.path());
  EXPECT_EQ(group.code, 2) << group.out;
}

// The shared-key mode: the same sessions under net::SharedIdentity of the key,
// the feeders named ratem-feed and ratem-world, the listener ratemctl.
TEST(ToolSessionsTest, TheSharedKeyRunsTheSameSessions) {
  TempDir dir;
  const fs::path key = dir.path() / "shared.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  const net::Key k = net::LoadKeyFile(key.string());
  SessionPort port(net::SharedIdentity(k, "A"), net::SharedAccepted(k), net::SessionRole::kSensor);
  CommandResult r =
      RunCommand({Binary("ratem-feed").string(), "--events", Events(dir.path(), 30).string(),
                  "--to", "A=" + port.address(), "--key-file", key.string(), "--speed", "10"},
                 dir.path());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("30 datagrams sealed, 0 not sent"), std::string::npos) << r.out;
  ASSERT_TRUE(port.WaitOpened(30, milliseconds(2000)));
  r = RunCommand({Binary("ratem-world").string(), "--duration", "3", "--speed", "20",
                  "--no-external", "--to", "sonar=" + port.address(), "--key-file", key.string()},
                 dir.path());
  EXPECT_EQ(r.code, 0) << r.out;
  std::this_thread::sleep_for(milliseconds(100));
  std::map<std::string, int> by_name;
  for (const SessionPort::Opened& o : port.opened()) {
    EXPECT_EQ(o.envelope.sender(), o.name);
    ++by_name[o.name];
  }
  std::printf("shared key: %d from ratem-feed, %d from ratem-world\n", by_name["ratem-feed"],
              by_name["ratem-world"]);
  EXPECT_EQ(by_name["ratem-feed"], 30);
  EXPECT_GT(by_name["ratem-world"], 10);
  // Another key: no answer, said, exit 1.
  const fs::path other = dir.path() / "other.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", other.string()}, dir.path()).code,
            0);
  r = RunCommand({Binary("ratem-feed").string(), "--events", Events(dir.path(), 5).string(), "--to",
                  "A=" + port.address(), "--key-file", other.string(), "--speed", "10"},
                 dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("no handshake answer from " + port.address()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(the shared key " + other.string() + "; 5 datagrams not sent)"),
            std::string::npos)
      << r.out;

  // ratemctl listen --key-file answers the daemon's sessions under the key.
  const int listen_port = FreeUdpPort();
  Process listen({Binary("ratemctl").string(), "listen", "127.0.0.1:" + std::to_string(listen_port),
                  "--json", "--count", "5", "--timeout-ms", "5000", "--key-file", key.string()},
                 dir.path() / "listen.jsonl");
  std::this_thread::sleep_for(milliseconds(200));
  SessionPort out(net::SharedIdentity(k, "A"), net::SharedAccepted(k), net::SessionRole::kResults);
  for (std::uint64_t s = 1; s <= 5; ++s) {
    wire::Envelope e;
    e.set_sender("A");
    e.set_instance(1);
    e.set_sequence(s);
    e.mutable_result()->set_event(1);
    out.Send(listen_port, e);
  }
  EXPECT_EQ(listen.Wait(milliseconds(5000)), 0) << listen.Log();
  const std::string printed = listen.Log();
  EXPECT_EQ(std::count(printed.begin(), printed.end(), '\n'), 5) << printed;
  // A multicast group has no sessions.
  r = RunCommand(
      {Binary("ratemctl").string(), "listen", "239.255.0.1:7600", "--key-file", key.string()},
      dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("not a multicast group"), std::string::npos) << r.out;
}

// Against ratemd: a feeder and a listener with identities of their own, the
// daemon with its own (input.sensor_keys, output.listener_keys); then the
// same under a shared key; a feeder the daemon does not accept fails, named.
TEST(ToolSessionsTest, FeederAndListenerWithRatemd) {
  TempDir dir;
  const fs::path daemon = Keygen(dir.path(), "A"), feeder = Keygen(dir.path(), "feeder1"),
                 console = Keygen(dir.path(), "console"), stranger = Keygen(dir.path(), "x");
  const fs::path key = dir.path() / "shared.key";
  ASSERT_EQ(RunCommand({Binary("ratemctl").string(), "keygen", key.string()}, dir.path()).code, 0);
  struct Mode {
    std::string name;
    std::vector<std::string> daemon, feed, listen;
  };
  const std::vector<Mode> modes = {
      {"identities",
       {"--identity.key_file=" + daemon.string(), "--input.sensor_keys=" + Pub(feeder),
        "--output.listener_keys=" + Pub(console)},
       {"--identity", feeder.string(), "--accept", Pub(daemon)},
       {"--identity", console.string(), "--accept", Pub(daemon)}},
      {"shared key",
       {"--input.key_file=" + key.string(), "--output.key_file=" + key.string()},
       {"--key-file", key.string()},
       {"--key-file", key.string()}},
  };
  const fs::path events = Events(dir.path(), 40);
  for (const Mode& m : modes) {
    SCOPED_TRACE(m.name);
    const DaemonPorts a = FreePorts();
    const int results = FreeUdpPort();
    std::vector<std::string> flags = m.daemon;
    flags.push_back("--output.to=127.0.0.1:" + std::to_string(results));
    auto pa = StartDaemon("A", a, {}, dir.path(), flags);
    ASSERT_FALSE(
        WaitFor(a, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
        << pa->Log();
    std::vector<std::string> listen_argv = {Binary("ratemctl").string(),
                                            "listen",
                                            "127.0.0.1:" + std::to_string(results),
                                            "--json",
                                            "--count",
                                            "40",
                                            "--timeout-ms",
                                            "8000"};
    listen_argv.insert(listen_argv.end(), m.listen.begin(), m.listen.end());
    Process listen(listen_argv, dir.path() / ("listen-" + std::to_string(results) + ".jsonl"));
    std::this_thread::sleep_for(milliseconds(200));
    std::vector<std::string> feed_argv = {Binary("ratem-feed").string(),
                                          "--events",
                                          events.string(),
                                          "--to",
                                          "A=" + a.input_address(),
                                          "--speed",
                                          "4"};
    feed_argv.insert(feed_argv.end(), m.feed.begin(), m.feed.end());
    const CommandResult fed = RunCommand(feed_argv, dir.path());
    EXPECT_EQ(fed.code, 0) << fed.out << pa->Log();
    EXPECT_EQ(listen.Wait(milliseconds(8000)), 0) << listen.Log() << pa->Log();
    std::istringstream lines(listen.Log());
    std::string line;
    int n = 0;
    while (std::getline(lines, line)) {
      if (line.rfind("{", 0) != 0)
        continue;
      const Json j = Json::parse(line);
      EXPECT_EQ(Str(j, "modality"), "A");
      EXPECT_EQ(Num(j, "sequence"), ++n);
    }
    const Json s = Status(a, dir.path());
    ASSERT_FALSE(s.is_null());
    std::printf("%s: ratem-feed sent 40 events, the daemon took %g, listen printed %d\n%s",
                m.name.c_str(), Num(s, "events_in"), n, fed.out.c_str());
    EXPECT_EQ(Num(s, "events_in"), 40) << pa->Log();
    EXPECT_EQ(n, 40);
    if (m.name != "identities")
      continue;
    // A feeder the daemon does not list: refused there, no answer here.
    const CommandResult refused =
        RunCommand({Binary("ratem-feed").string(), "--events", events.string(), "--to",
                    "A=" + a.input_address(), "--speed", "20", "--identity", stranger.string(),
                    "--accept", Pub(daemon)},
                   dir.path());
    EXPECT_EQ(refused.code, 1) << refused.out;
    EXPECT_NE(refused.out.find("ratem-feed: error: no handshake answer from " + a.input_address() +
                               ": is this tool's key"),
              std::string::npos)
        << refused.out;
    EXPECT_EQ(Num(Status(a, dir.path()), "events_in"), 40);
  }
}

}  // namespace
}  // namespace ratem::testing
