// Writes valid datagrams of every payload kind into DIR, as the seed corpus
// of fuzz_decode: fuzz_seeds DIR.
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "net/codec.h"
#include "net/fragments.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seeds DIR\n");
    return 2;
  }
  using ratem::net::MakeEnvelope;
  std::vector<std::pair<std::string, ratem::wire::Envelope>> seeds;
  auto add = [&](const std::string& name) -> ratem::wire::Envelope& {
    seeds.emplace_back(name, MakeEnvelope("laser", 0x1234abcd, seeds.size() + 1));
    return seeds.back().second;
  };
  {
    auto& e = add("hello");
    e.mutable_hello()->set_listen("127.0.0.1:7500");
    auto* k = e.mutable_hello()->add_known();
    k->set_name("sonar");
    k->set_address("127.0.0.1:7510");
  }
  add("heartbeat").mutable_heartbeat()->set_listen("127.0.0.1:7500");
  add("bye").mutable_bye();
  {
    auto* a = add("activation").mutable_activation();
    a->set_receptor(7);
    a->set_activity(0.9);
    a->set_map_id(0x77);
  }
  add("status_request").mutable_status_request()->set_nonce(42);
  {
    auto* s = add("status_reply").mutable_status_reply();
    s->set_nonce(42);
    s->set_name("laser");
    s->set_uptime_s(12.5);
    s->set_h(0.5);
    s->set_predictions(20);
    s->set_hits(9);
    for (int i = 0; i < ratem::net::kStatusSources; ++i) {
      s->add_predictions_by_source(5);
      s->add_hits_by_source(i < 1 ? 3 : 2);
    }
    auto* p = s->add_peers();
    p->set_name("sonar");
    p->set_address("127.0.0.1:7510");
    p->set_alive(true);
  }
  {
    auto* s = add("sensor_sample").mutable_sensor_sample();
    for (int i = 0; i < 16; ++i)
      s->add_values(1.0f + 0.1f * static_cast<float>(i));
    s->set_t_s(12.5);
  }
  {
    auto* s = add("sensor_sample_geometry").mutable_sensor_sample();
    for (int i = 0; i < 90; ++i)
      s->add_values(2.0f + 0.05f * static_cast<float>(i % 20));
    s->set_t_s(13.0);
    s->mutable_geometry()->set_first_angle_rad(-1.5707963267948966);
    s->mutable_geometry()->set_increment_rad(0.035299);
    s->mutable_geometry()->set_max_range_m(8.0);
  }
  add("event_sample").mutable_event_sample()->set_event(3);
  {
    auto* r = add("result").mutable_result();
    r->set_event(3);
    r->set_receptor(17);
    r->set_activity(0.9);
    r->set_recognised(true);
    r->set_t_s(12.5);
    r->set_predicted(true);
    r->set_predicted_event(4);
    r->set_predicted_t_s(13.5);
    r->set_confidence(0.8);
    r->set_prediction_source(ratem::wire::PREDICTION_SOURCE_WINNER);
    r->set_forecast_event(4);
    r->set_h(0.7);
    r->mutable_alignment()->set_dx_m(0.25);
    r->mutable_alignment()->set_dy_m(-0.1);
    r->mutable_alignment()->set_dtheta_rad(0.05);
    r->mutable_alignment()->set_quality(0.9);
  }
  {
    // A 700-value scan as its 3 fragments: the first (t_s, geometry) and
    // the last.
    std::vector<float> scan(700);
    for (std::size_t i = 0; i < scan.size(); ++i)
      scan[i] = 0.5f + 0.01f * static_cast<float>(i % 300);
    ratem::wire::ScanGeometry g;
    g.set_first_angle_rad(-2.356);
    g.set_increment_rad(0.0067);
    g.set_max_range_m(30.0);
    const std::vector<ratem::wire::Envelope> parts = ratem::net::SplitSample(scan, 12.5, &g, 3);
    add("sample_fragment_first").MergeFrom(parts.front());
    add("sample_fragment_last").MergeFrom(parts.back());
  }
  for (const auto& [name, envelope] : seeds) {
    const std::vector<std::uint8_t> bytes = ratem::net::Encode(envelope);
    std::ofstream(std::string(argv[1]) + "/" + name, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  }
  return 0;
}
