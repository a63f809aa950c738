// The Python client (scripts/python/ratem_client.py): its
// datagrams byte for byte against the C++ codec (MAC, fragment layout, status
// padding), its reading of results the C++ codec wrote, its errors, and the
// client and the example driver against real ratemd processes over real UDP
// on loopback. The Python halves are tests/python/*.py, run by Debian's
// /usr/bin/python3 with python3-protobuf and the generated ratem_pb2.py.

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "harness.h"
#include "net/codec.h"
#include "net/fragments.h"
#include "net/identity.h"

namespace ratem::testing {
namespace {

using std::chrono::milliseconds;

constexpr char kPython[] = "/usr/bin/python3";

fs::path Pb2Dir() {
  return fs::path(RATEM_BINARY_DIR) / "proto" / "python";
}

// Debian's python3 with python3-protobuf, and the generated module.
bool PythonReady() {
  static const bool ready =
      std::system(
          (std::string(kPython) + " -c 'import google.protobuf' >/dev/null 2>&1").c_str()) == 0 &&
      fs::exists(Pb2Dir() / "ratem_pb2.py");
  return ready;
}

std::string NotReady() {
  return std::string(kPython) + " without python3-protobuf, or no " +
         (Pb2Dir() / "ratem_pb2.py").string() + " (target ratem_proto_python)";
}

// Runs a Python script of the source tree with the client module and
// ratem_pb2 on its path; standard output and error together.
CommandResult RunPython(const std::string& script, const std::vector<std::string>& args,
                        const fs::path& dir) {
  std::vector<std::string> argv = {
      "env", "PYTHONPATH=" + (fs::path(RATEM_SOURCE_DIR) / "scripts" / "python").string(),
      "RATEM_PB2_DIR=" + Pb2Dir().string(), kPython,
      (fs::path(RATEM_SOURCE_DIR) / script).string()};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunCommand(argv, dir);
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    lines.push_back(line);
  return lines;
}

// The last line of `text` that is a JSON object (a warning may precede it).
Json LastJson(const std::string& text) {
  const std::vector<std::string> lines = Lines(text);
  for (auto it = lines.rbegin(); it != lines.rend(); ++it) {
    if (!it->empty() && it->front() == '{')
      return Json::parse(*it);
  }
  ADD_FAILURE() << "no JSON line in: " << text;
  return {};
}

std::string Hex(const std::vector<std::uint8_t>& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (const std::uint8_t b : bytes) {
    out.push_back(digits[b >> 4]);
    out.push_back(digits[b & 15]);
  }
  return out;
}

std::vector<std::uint8_t> FromHex(const std::string& hex) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
    out.push_back(static_cast<std::uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  return out;
}

// The cases of tests/python/codec_vectors.py, built with the C++ codec.
constexpr std::uint64_t kInstance = 0x0123456789ABCDEFULL;
constexpr std::uint64_t kStatusInstance = 0xFEDCBA9876543210ULL;
constexpr std::uint64_t kStatusNonce = 0x1122334455667788ULL;

struct Vectors {
  std::vector<std::pair<std::string, std::vector<std::uint8_t>>> datagrams;
  std::vector<net::WholeSample> fragmented;  // the samples sent as fragments, in order
};

Vectors CppVectors(const net::Key& key) {
  Vectors out;
  std::map<std::string, std::uint64_t> sequence;
  std::uint64_t split = 0;
  wire::ScanGeometry geometry;
  geometry.set_first_angle_rad(-std::numbers::pi / 2);
  geometry.set_increment_rad(std::numbers::pi / 360);
  geometry.set_max_range_m(30.0);
  const auto seal = [&](const std::string& to, wire::Envelope e) {
    e.set_sender("py-vectors");
    e.set_instance(kInstance);
    e.set_sequence(++sequence[to]);
    out.datagrams.emplace_back(to, net::Encode(e, &key));
  };
  const auto sample = [&](const std::string& to, int n, int offset, std::optional<double> t_s,
                          const wire::ScanGeometry* g) {
    std::vector<float> v(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k)
      v[static_cast<std::size_t>(k)] = static_cast<float>(0.5 + 0.01 * k + offset);
    const bool fragmented = static_cast<std::size_t>(n) > net::kMaxSampleValues;
    for (wire::Envelope& e : net::SplitSample(v, t_s, g, fragmented ? ++split : 0))
      seal(to, std::move(e));
    if (fragmented) {
      net::WholeSample w;
      w.values = v;
      w.t_s = t_s;
      if (g != nullptr)
        w.geometry = *g;
      out.fragmented.push_back(std::move(w));
    }
  };
  const auto event = [&](const std::string& to, std::int64_t id, std::optional<double> t_s) {
    wire::Envelope e;
    e.mutable_event_sample()->set_event(id);
    if (t_s)
      e.mutable_event_sample()->set_t_s(*t_s);
    seal(to, std::move(e));
  };
  const std::string a = "127.0.0.1:9";
  const std::string b = "127.0.0.1:10";
  sample(a, 5, 1, std::nullopt, nullptr);
  sample(a, 315, 2, 12.5, &geometry);
  sample(a, 316, 3, 0.0, nullptr);
  sample(a, 4096, 4, 1e9 + 0.123, &geometry);
  event(a, 3, 2.25);
  event(b, 7, std::nullopt);
  event(a, 0, std::nullopt);
  sample(a, 600, 5, std::nullopt, &geometry);
  sample(b, 900, 6, -4.0, nullptr);
  out.datagrams.emplace_back("status",
                             net::EncodeStatusRequest("ratemctl", kStatusInstance, kStatusNonce));
  return out;
}

TEST(PythonClientCodec, DatagramsAreByteForByteTheCppCodecs) {
  if (!PythonReady())
    GTEST_SKIP() << NotReady();
  TempDir dir;
  const fs::path key_file = dir.path() / "in.key";
  net::WriteNewKeyFile(key_file.string());
  const net::Key key = net::LoadKeyFile(key_file.string());
  const CommandResult py =
      RunPython("tests/python/codec_vectors.py", {"encode", key_file.string()}, dir.path());
  ASSERT_EQ(py.code, 0) << py.out;
  const Vectors cpp = CppVectors(key);
  const std::vector<std::string> lines = Lines(py.out);
  ASSERT_EQ(lines.size(), cpp.datagrams.size()) << py.out;
  // 5 values, 315, 316 (2 fragments), 4096 (14), two events, one more, 600
  // (2), 900 (3), the status request.
  ASSERT_EQ(cpp.datagrams.size(), 1u + 1 + 2 + 14 + 3 + 2 + 3 + 1);

  net::FragmentAssembler assembler;
  std::vector<net::WholeSample> reassembled;
  net::Key wrong = key;
  wrong.bytes[0] ^= 1;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::size_t space = lines[i].find(' ');
    ASSERT_NE(space, std::string::npos) << lines[i];
    const std::string to = lines[i].substr(0, space);
    const std::vector<std::uint8_t> bytes = FromHex(lines[i].substr(space + 1));
    const auto& [cpp_to, cpp_bytes] = cpp.datagrams[i];
    EXPECT_EQ(to, cpp_to) << "datagram " << i;
    EXPECT_EQ(Hex(bytes), Hex(cpp_bytes)) << "datagram " << i << " to " << to;
    ASSERT_LE(bytes.size(), net::kMaxDatagram);
    if (to == "status") {
      EXPECT_EQ(bytes.size(), net::kStatusRequestSize);
      EXPECT_TRUE(net::Decode(bytes.data(), bytes.size()).ok());
      continue;
    }
    // The MAC: the field tag, its length, HMAC-SHA-512-256 over the rest.
    ASSERT_GT(bytes.size(), net::kMacTrailerBytes);
    EXPECT_EQ(bytes[bytes.size() - net::kMacTrailerBytes], net::kMacTag);
    EXPECT_EQ(bytes[bytes.size() - net::kMacTrailerBytes + 1], net::kMacBytes);
    net::Decoded d = net::Decode(bytes.data(), bytes.size(), &key);
    ASSERT_TRUE(d.ok()) << "datagram " << i << ": " << d.detail;
    EXPECT_EQ(net::Decode(bytes.data(), bytes.size(), &wrong).error, net::DecodeError::kBadMac);
    EXPECT_EQ(net::Decode(bytes.data(), bytes.size()).error, net::DecodeError::kBadMac);
    EXPECT_EQ(d.envelope.sender(), "py-vectors");
    EXPECT_EQ(d.envelope.instance(), kInstance);
    if (d.envelope.has_sample_fragment()) {
      net::WholeSample whole;
      std::string why;
      const auto verdict = assembler.Add(d.envelope.sender(), d.envelope.instance(),
                                         d.envelope.sample_fragment(), 0.0, whole, why);
      ASSERT_NE(verdict, net::FragmentAssembler::Verdict::kRefused) << why;
      if (verdict == net::FragmentAssembler::Verdict::kComplete)
        reassembled.push_back(whole);
    }
  }
  // Sequence numbers per destination: B's own count, from 1.
  {
    const std::string& last_b = lines[lines.size() - 2];
    const std::vector<std::uint8_t> bytes = FromHex(last_b.substr(last_b.find(' ') + 1));
    const net::Decoded d = net::Decode(bytes.data(), bytes.size(), &key);
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d.envelope.sequence(), 4u);  // event 7, then the 900 values: 3 fragments
  }
  ASSERT_EQ(reassembled.size(), cpp.fragmented.size());
  for (std::size_t i = 0; i < reassembled.size(); ++i) {
    EXPECT_EQ(reassembled[i].values, cpp.fragmented[i].values) << "sample " << i;
    EXPECT_EQ(reassembled[i].t_s, cpp.fragmented[i].t_s) << "sample " << i;
    EXPECT_EQ(reassembled[i].geometry.has_value(), cpp.fragmented[i].geometry.has_value());
  }
  EXPECT_EQ(assembler.counters().samples_reassembled, 4u);
  EXPECT_EQ(assembler.counters().fragments_refused, 0u);
}

TEST(PythonClientCodec, ReadsResultsTheCppCodecWrites) {
  if (!PythonReady())
    GTEST_SKIP() << NotReady();
  TempDir dir;
  const fs::path key_file = dir.path() / "out.key";
  net::WriteNewKeyFile(key_file.string());
  const net::Key key = net::LoadKeyFile(key_file.string());
  net::Key wrong = key;
  wrong.bytes[31] ^= 0x80;
  constexpr std::uint64_t kLaser = 0x00000A0B0C0D0E0FULL;
  const auto result = [&](const std::string& sender, std::uint64_t sequence, const net::Key* k) {
    wire::Envelope e = net::MakeEnvelope(sender, kLaser, sequence);
    wire::Result* r = e.mutable_result();
    r->set_event(static_cast<std::int64_t>(sequence) + 10);
    r->set_receptor(40 + sequence);
    r->set_activity(0.75);
    r->set_recognised(sequence % 2 == 1);
    r->set_t_s(100.0 + static_cast<double>(sequence));
    r->set_wall_time_s(1.8e9);
    r->set_map_id(0xFEEDFACECAFEBEEFULL);
    if (sequence == 1) {
      r->set_predicted(true);
      r->set_predicted_receptor(7);
      r->set_predicted_event(12);
      r->set_predicted_t_s(101.5);
      r->set_predicted_tolerance_s(0.25);
      r->set_confidence(0.625);
      r->set_prediction_source(wire::PREDICTION_SOURCE_FRONT);
      r->set_forecast_event(12);
      r->mutable_alignment()->set_dx_m(0.5);
      r->mutable_alignment()->set_dy_m(-0.25);
      r->mutable_alignment()->set_dtheta_rad(0.125);
      r->mutable_alignment()->set_quality(0.875);
    }
    r->set_h(0.5);
    return Hex(net::Encode(e, k));
  };
  wire::Envelope not_result = net::MakeEnvelope("laser", kLaser, 9);
  not_result.mutable_event_sample()->set_event(1);
  std::ostringstream file;
  file << result("laser", 1, &key) << "\n"
       << result("laser", 2, &key) << "\n"
       << result("laser", 2, &key) << "\n"  // a duplicate
       << result("laser", 3, &key) << "\n"
       << result("laser", 5, &key) << "\n"     // 4 lost
       << result("laser", 6, &wrong) << "\n"   // bad MAC
       << result("laser", 7, nullptr) << "\n"  // no MAC
       << Hex(net::Encode(not_result, &key)) << "\n"
       << result("sonar", 1, &key) << "\n";
  const std::string hex_file = dir.Write("results.hex", file.str());
  const CommandResult py = RunPython("tests/python/codec_vectors.py",
                                     {"decode", key_file.string(), hex_file}, dir.path());
  ASSERT_EQ(py.code, 0) << py.out;
  std::vector<Json> taken;
  for (const std::string& line : Lines(py.out)) {
    if (!line.empty() && line.front() == '{')
      taken.push_back(Json::parse(line));
  }
  ASSERT_EQ(taken.size(), 6u) << py.out;  // 5 results and the counts
  const Json& counts = taken.back();
  EXPECT_EQ(Num(counts, "received"), 5);
  EXPECT_EQ(Num(counts, "duplicates"), 1);
  EXPECT_EQ(Num(counts, "lost"), 1);
  EXPECT_EQ(Num(counts, "refused"), 3);
  ASSERT_EQ(counts.at("errors").size(), 3u);
  EXPECT_NE(counts.at("errors")[0].get<std::string>().find("bad_mac: MAC does not match"),
            std::string::npos)
      << counts;
  EXPECT_NE(counts.at("errors")[1].get<std::string>().find("bad_mac"), std::string::npos);
  EXPECT_NE(counts.at("errors")[2].get<std::string>().find("not a Result"), std::string::npos);

  const Json& first = taken[0];
  // ratemctl listen --json's keys, in its order, with wall_time_s after t_s.
  std::vector<std::string> keys;
  for (const std::string& line : Lines(py.out)) {
    if (!line.empty() && line.front() == '{') {
      keys = Keys(nlohmann::ordered_json::parse(line));
      break;
    }
  }
  EXPECT_EQ(keys, (std::vector<std::string>{"modality",
                                            "instance",
                                            "sequence",
                                            "event",
                                            "receptor",
                                            "activity",
                                            "recognised",
                                            "t_s",
                                            "wall_time_s",
                                            "map_id",
                                            "predicted",
                                            "predicted_receptor",
                                            "predicted_event",
                                            "predicted_t_s",
                                            "predicted_tolerance_s",
                                            "confidence",
                                            "prediction_source",
                                            "forecast_event",
                                            "dx_m",
                                            "dy_m",
                                            "dtheta_rad",
                                            "match_quality",
                                            "h"}));
  EXPECT_EQ(Str(first, "modality"), "laser");
  EXPECT_EQ(Str(first, "instance"), "00000a0b0c0d0e0f");
  EXPECT_EQ(Num(first, "sequence"), 1);
  EXPECT_EQ(Num(first, "event"), 11);
  EXPECT_EQ(Num(first, "receptor"), 41);
  EXPECT_EQ(Num(first, "activity"), 0.75);
  EXPECT_TRUE(first.at("recognised").get<bool>());
  EXPECT_EQ(Num(first, "t_s"), 101.0);
  EXPECT_EQ(Num(first, "wall_time_s"), 1.8e9);
  EXPECT_EQ(Str(first, "map_id"), "feedfacecafebeef");
  EXPECT_TRUE(first.at("predicted").get<bool>());
  EXPECT_EQ(Num(first, "predicted_receptor"), 7);
  EXPECT_EQ(Num(first, "predicted_event"), 12);
  EXPECT_EQ(Num(first, "predicted_t_s"), 101.5);
  EXPECT_EQ(Num(first, "predicted_tolerance_s"), 0.25);
  EXPECT_EQ(Num(first, "confidence"), 0.625);
  EXPECT_EQ(Str(first, "prediction_source"), "front");
  EXPECT_EQ(Num(first, "forecast_event"), 12);
  EXPECT_EQ(Num(first, "dx_m"), 0.5);
  EXPECT_EQ(Num(first, "dy_m"), -0.25);
  EXPECT_EQ(Num(first, "dtheta_rad"), 0.125);
  EXPECT_EQ(Num(first, "match_quality"), 0.875);
  EXPECT_EQ(Num(first, "h"), 0.5);
  const Json& second = taken[1];
  EXPECT_FALSE(second.at("predicted").get<bool>());
  EXPECT_FALSE(second.contains("confidence"));
  EXPECT_FALSE(second.contains("forecast_event"));
  EXPECT_FALSE(second.contains("dx_m"));
  EXPECT_EQ(Num(taken[3], "sequence"), 5);
  EXPECT_EQ(Str(taken[4], "modality"), "sonar");
}

TEST(PythonClientErrors, BadKeysOversizeNoReplyAndNothingListening) {
  if (!PythonReady())
    GTEST_SKIP() << NotReady();
  TempDir dir;
  const CommandResult py =
      RunPython("tests/python/client_errors.py", {dir.path().string()}, dir.path());
  EXPECT_EQ(py.code, 0) << py.out;
  EXPECT_EQ(py.out.find("FAILED"), std::string::npos) << py.out;
  std::printf("%s", py.out.c_str());
}

// ratemd flags of the daemons the client talks to: results to `out`, a fixed
// precision; `keys` the keyed sensor port and results.
std::vector<std::string> LiveFlags(std::vector<std::string> keys, int out) {
  for (const std::string& f :
       {"--output.to=127.0.0.1:" + std::to_string(out), std::string("--clustering.precision=0.5"),
        std::string("--mapping.t_pmax_s=0.01"), std::string("--node.warmup=0")})
    keys.push_back(f);
  return keys;
}

std::string Local(int port) {
  return "127.0.0.1:" + std::to_string(port);
}

// The client against three daemons whose sensor ports and results travel in
// sessions: under shared keys (input.key_file, output.key_file), or with
// identities (the client's public file in input.sensor_keys and
// output.listener_keys, the daemons' own in its --accept).
void RunLiveClient(bool identities) {
  if (!PythonReady())
    GTEST_SKIP() << NotReady();
  TempDir dir;
  const fs::path in_key = dir.path() / "in.key";
  const fs::path out_key = dir.path() / "out.key";
  const fs::path wrong_key = dir.path() / "wrong.key";
  const fs::path py_id = dir.path() / "py-live.id";
  const fs::path stranger_id = dir.path() / "py-stranger.id";
  std::vector<std::string> keys;
  std::vector<std::string> client;
  if (identities) {
    net::WriteNewIdentity(py_id.string(), "py-live");
    net::WriteNewIdentity(stranger_id.string(), "py-stranger");
    client = {"--identity", py_id.string(), "--wrong-identity", stranger_id.string()};
  } else {
    for (const fs::path& k : {in_key, out_key, wrong_key})
      net::WriteNewKeyFile(k.string());
    keys = {"--input.key_file=" + in_key.string(), "--output.key_file=" + out_key.string()};
    client = {"--key",          in_key.string(), "--output-key",
              out_key.string(), "--wrong-key",   wrong_key.string()};
  }
  // Each daemon's flags: with identities, its own identity file too.
  const auto flags = [&](const std::string& name, int out) {
    std::vector<std::string> f = keys;
    if (identities) {
      const fs::path id = dir.path() / (name + ".id");
      net::WriteNewIdentity(id.string(), name);
      f = {"--identity.key_file=" + id.string(), "--input.sensor_keys=" + py_id.string() + ".pub",
           "--output.listener_keys=" + py_id.string() + ".pub"};
      client.insert(client.end(), {"--accept", id.string() + ".pub"});
    }
    return LiveFlags(f, out);
  };
  const DaemonPorts big = FreePorts();
  const DaemonPorts small = FreePorts();
  const DaemonPorts events = FreePorts();
  const int results = FreeUdpPort();
  const int out_relay = FreeUdpPort();
  const int in_relay = FreeUdpPort();
  // The results reach the client through a relay that duplicates and
  // reorders them (the handshakes too, both ways); the fragments reach the
  // big daemon reordered.
  Process relay_out({Binary("ratem-relay").string(), "--listen", Local(out_relay), "--to",
                     Local(results), "--duplicate", "0.5", "--reorder", "0.2", "--seed", "3",
                     "--stats", (dir.path() / "out-relay.json").string()},
                    dir.path() / "out-relay.log");
  Process relay_in({Binary("ratem-relay").string(), "--listen", Local(in_relay), "--to",
                    big.input_address(), "--reorder", "0.3", "--reorder-hold-ms", "20", "--seed",
                    "4", "--stats", (dir.path() / "in-relay.json").string()},
                   dir.path() / "in-relay.log");
  auto pb = StartDaemon("big", big, {}, dir.path(), flags("big", out_relay));
  auto ps = StartDaemon("small", small, {}, dir.path(), flags("small", out_relay));
  auto pe = StartDaemon("events", events, {}, dir.path(), flags("events", out_relay));
  for (const DaemonPorts* p : {&big, &small, &events}) {
    ASSERT_FALSE(
        WaitFor(*p, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
        << pb->Log() << ps->Log() << pe->Log();
  }
  ASSERT_TRUE(relay_out.Running()) << relay_out.Log();
  ASSERT_TRUE(relay_in.Running()) << relay_in.Log();

  std::vector<std::string> args = {
      "--big",     Local(in_relay),        "--big-status",    big.status_address(),
      "--small",   small.input_address(),  "--small-status",  small.status_address(),
      "--events",  events.input_address(), "--events-status", events.status_address(),
      "--results", Local(results)};
  args.insert(args.end(), client.begin(), client.end());
  const CommandResult py = RunPython("tests/python/live_client.py", args, dir.path());
  ASSERT_EQ(py.code, 0) << py.out << pb->Log();
  const Json j = LastJson(py.out);
  ASSERT_FALSE(j.is_null()) << py.out;
  std::printf("python client (%s): %s\n", identities ? "identities" : "shared keys",
              j.dump().c_str());
  const Json& sb = j.at("status").at("big");
  const Json& ss = j.at("status").at("small");
  const Json& se = j.at("status").at("events");
  const Json& after = j.at("status").at("small_after");
  EXPECT_EQ(Str(j, "name"), "py-live");

  // 30 samples of 1000 values, 4 fragments each, reordered, all reassembled.
  EXPECT_EQ(Num(sb, "samples_in"), 30) << pb->Log();
  EXPECT_EQ(Num(sb, "fragments_in"), 120);
  EXPECT_EQ(Num(sb, "samples_reassembled"), 30);
  EXPECT_EQ(Num(sb, "samples_incomplete"), 0);
  EXPECT_EQ(Num(sb, "fragments_refused"), 0);
  EXPECT_EQ(Num(sb, "inputs_rejected"), 0);
  EXPECT_EQ(Num(sb, "dropped_replayed"), 0);
  EXPECT_EQ(Num(sb, "dropped_refused"), 0);
  EXPECT_EQ(Str(sb, "name"), "big");
  EXPECT_EQ(j.at("datagrams").at(Local(in_relay)).get<int>(), 120);
  // 30 samples of 100 values, one datagram each.
  EXPECT_EQ(Num(ss, "samples_in"), 30) << ps->Log();
  EXPECT_EQ(Num(ss, "fragments_in"), 0);
  EXPECT_EQ(Num(ss, "samples_reassembled"), 0);
  EXPECT_EQ(j.at("datagrams").at(small.input_address()).get<int>(), 30);
  EXPECT_EQ(Num(se, "events_in"), 40) << pe->Log();
  EXPECT_EQ(j.at("sequences").at(events.input_address()).get<int>(), 40);
  for (const auto& [to, in_session] : j.at("in_session").items())
    EXPECT_TRUE(in_session.get<bool>()) << to;
  // Each daemon: a session with the client's sender and one with its reader.
  for (const Json* s : {&sb, &ss, &se}) {
    EXPECT_GE(Num(*s, "handshakes_completed"), 2) << s->dump();
    EXPECT_EQ(Num(*s, "handshakes_refused"), 0) << s->dump();
    EXPECT_EQ(Num(*s, "dropped_bad_mac"), 0);
  }
  // Refused: the wrong key (or the unlisted key, and ours under another
  // name) at the handshake, the plain Envelopes as outside a session, the
  // Envelopes under another sender than their session's name; nothing taken.
  const Json& wrong = j.at("wrong");
  EXPECT_EQ(wrong.size(), identities ? 2u : 1u) << wrong;
  for (const auto& [name, what] : wrong.items())
    EXPECT_NE(what.get<std::string>().find("no session with"), std::string::npos) << name;
  EXPECT_GE(Num(after, "handshakes_refused"), identities ? 2 : 1) << ps->Log();
  EXPECT_GE(Num(after, "sealed_dropped") - Num(ss, "sealed_dropped"), 3) << after;
  EXPECT_TRUE(j.at("misnamed_session").get<bool>());
  EXPECT_EQ(Num(after, "dropped_refused") - Num(ss, "dropped_refused"), 2) << ps->Log();
  EXPECT_EQ(Num(after, "samples_in"), 30);
  const Json ctl = Status(small, dir.path(), 2000);
  ASSERT_FALSE(ctl.is_null());
  EXPECT_EQ(Num(ctl, "samples_in"), 30);

  // One result per local event of each daemon, each once, none lost, in a
  // session each daemon started with the reader; the relay's copies dropped
  // by the sessions' replay windows before the reader decodes them.
  const Json& by = j.at("results");
  EXPECT_EQ(by.at("events").get<int>(), 40) << j;
  EXPECT_EQ(by.at("big").get<double>(), Num(sb, "scored_events")) << j;
  EXPECT_EQ(by.at("small").get<double>(), Num(ss, "scored_events")) << j;
  EXPECT_GE(by.at("big").get<int>(), 5);
  EXPECT_GE(by.at("small").get<int>(), 5);
  for (const auto& [modality, in_order] : j.at("results_in_order").items())
    EXPECT_TRUE(in_order.get<bool>()) << modality;
  EXPECT_EQ(Num(j, "lost"), 0);
  EXPECT_EQ(Num(j, "refused"), 0);
  EXPECT_EQ(Num(j, "duplicates"), 0);
  const Json& rs = j.at("reader_sessions");
  EXPECT_GT(Num(rs, "sealed_replayed"), 0) << rs;
  EXPECT_GE(Num(rs, "handshakes_answered"), 3) << rs;
  EXPECT_EQ(Num(rs, "sealed_bad"), 0) << rs;
  EXPECT_EQ(Num(j.at("sender_sessions"), "handshakes_completed"), 3) << j.at("sender_sessions");
  EXPECT_EQ(Num(j, "received"),
            by.at("events").get<int>() + by.at("big").get<int>() + by.at("small").get<int>());
  const Json& first = j.at("first_result");
  EXPECT_EQ(Num(first, "sequence"), 1);

  relay_in.Signal(SIGTERM);
  relay_out.Signal(SIGTERM);
  ASSERT_EQ(relay_in.Wait(milliseconds(3000)), 0) << relay_in.Log();
  ASSERT_EQ(relay_out.Wait(milliseconds(3000)), 0) << relay_out.Log();
  std::ifstream in_stats(dir.path() / "in-relay.json");
  const Json in_relay_stats = Json::parse(in_stats);
  EXPECT_GT(Num(in_relay_stats, "reordered"), 0) << in_relay_stats;
}

TEST(PythonClientDaemons, SamplesFragmentsEventsResultsAndStatusUnderSharedKeys) {
  RunLiveClient(false);
}

TEST(PythonClientDaemons, SamplesFragmentsEventsResultsAndStatusWithIdentities) {
  RunLiveClient(true);
}

TEST(PythonClientDaemons, ExampleDriverFeedsACarmenLogEndToEnd) {
  if (!PythonReady())
    GTEST_SKIP() << NotReady();
  TempDir dir;
  const fs::path key = dir.path() / "ratem.key";
  net::WriteNewKeyFile(key.string());
  const DaemonPorts laser = FreePorts();
  const int results = FreeUdpPort();
  auto pl = StartDaemon("laser", laser, {}, dir.path(),
                        {"--input.key_file=" + key.string(), "--output.to=" + Local(results),
                         "--clustering.features=scan_match", "--clustering.match_auto_scans=20"});
  ASSERT_FALSE(
      WaitFor(laser, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pl->Log();
  const std::string log =
      (fs::path(RATEM_SOURCE_DIR) / "tests/data/radish-freiburg-101-corrected.log.gz").string();
  const CommandResult py = RunPython(
      "scripts/python/example_driver.py",
      {"--to", laser.input_address(), "--results", Local(results), "--status",
       laser.status_address(), "--key-file", key.string(), "--carmen", log, "--rate", "50"},
      dir.path());
  ASSERT_EQ(py.code, 0) << py.out << pl->Log();
  std::printf("%s", py.out.substr(py.out.size() > 1200 ? py.out.size() - 1200 : 0).c_str());
  // 292 scans of 360 beams: two fragments each.
  EXPECT_NE(py.out.find("sent 292 scans (584 datagrams)"), std::string::npos) << py.out;
  EXPECT_NE(py.out.find("result laser #1:"), std::string::npos) << py.out;
  EXPECT_NE(py.out.find("status of laser: samples_in "), std::string::npos) << py.out;
  EXPECT_NE(py.out.find(", lost 0, refused 0"), std::string::npos) << py.out;
  const Json s = WaitFor(laser, dir.path(), milliseconds(10000),
                         [](const Json& j) { return Num(j, "samples_in") >= 292; });
  ASSERT_FALSE(s.is_null());
  EXPECT_EQ(Num(s, "samples_in"), 292) << pl->Log();
  EXPECT_EQ(Num(s, "dropped_bad_mac"), 0);
  EXPECT_EQ(Num(s, "inputs_rejected"), 0) << pl->Log();

  // Where nothing listens, the driver says so and exits 1.
  const CommandResult none =
      RunPython("scripts/python/example_driver.py",
                {"--to", Local(FreeUdpPort()), "--synthetic", "5", "--rate", "100"}, dir.path());
  EXPECT_EQ(none.code, 1) << none.out;
  EXPECT_NE(none.out.find("nothing listens on"), std::string::npos) << none.out;
}

TEST(PythonClientDaemons, ExampleDriverWithIdentities) {
  if (!PythonReady())
    GTEST_SKIP() << NotReady();
  TempDir dir;
  // As the shipped configs: one identity sends, another takes the results.
  const fs::path driver = dir.path() / "driver.id";
  const fs::path listener = dir.path() / "listener.id";
  const fs::path laser_id = dir.path() / "laser.id";
  net::WriteNewIdentity(driver.string(), "driver");
  net::WriteNewIdentity(listener.string(), "listener");
  net::WriteNewIdentity(laser_id.string(), "laser");
  const DaemonPorts laser = FreePorts();
  const int results = FreeUdpPort();
  auto pl = StartDaemon("laser", laser, {}, dir.path(),
                        {"--identity.key_file=" + laser_id.string(),
                         "--input.sensor_keys=" + driver.string() + ".pub",
                         "--output.listener_keys=" + listener.string() + ".pub",
                         "--output.to=" + Local(results), "--node.warmup=0"});
  ASSERT_FALSE(
      WaitFor(laser, dir.path(), milliseconds(3000), [](const Json&) { return true; }).is_null())
      << pl->Log();
  const std::vector<std::string> keys = {
      "--identity",      driver.string(), "--listener-identity",
      listener.string(), "--accept",      laser_id.string() + ".pub"};
  std::vector<std::string> args = {"--to",        laser.input_address(),
                                   "--results",   Local(results),
                                   "--status",    laser.status_address(),
                                   "--synthetic", "40",
                                   "--rate",      "100"};
  args.insert(args.end(), keys.begin(), keys.end());
  const CommandResult py = RunPython("scripts/python/example_driver.py", args, dir.path());
  ASSERT_EQ(py.code, 0) << py.out << pl->Log();
  std::printf("%s", py.out.substr(py.out.size() > 600 ? py.out.size() - 600 : 0).c_str());
  // 40 scans of 720 beams: three fragments each.
  EXPECT_NE(py.out.find("sent 40 scans (120 datagrams)"), std::string::npos) << py.out;
  EXPECT_NE(py.out.find("result laser #1:"), std::string::npos) << py.out;
  EXPECT_NE(py.out.find(", lost 0, refused 0"), std::string::npos) << py.out;
  const Json s = WaitFor(laser, dir.path(), milliseconds(5000),
                         [](const Json& j) { return Num(j, "samples_in") >= 40; });
  ASSERT_FALSE(s.is_null());
  EXPECT_EQ(Num(s, "samples_in"), 40) << pl->Log();
  EXPECT_EQ(Num(s, "handshakes_refused"), 0);
  EXPECT_EQ(Num(s, "dropped_refused"), 0);

  // A daemon that does not list the driver's key: no session, exit 1.
  const fs::path other = dir.path() / "other.id";
  net::WriteNewIdentity(other.string(), "other");
  std::vector<std::string> refused = {
      "--to", laser.input_address(), "--synthetic",  "3",        "--rate",
      "100",  "--identity",          other.string(), "--accept", laser_id.string() + ".pub"};
  const CommandResult no = RunPython("scripts/python/example_driver.py", refused, dir.path());
  EXPECT_EQ(no.code, 1) << no.out;
  EXPECT_NE(no.out.find("no session with " + laser.input_address()), std::string::npos) << no.out;
}

}  // namespace
}  // namespace ratem::testing
