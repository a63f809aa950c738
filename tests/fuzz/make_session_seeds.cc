// Writes the seed corpus of fuzz_session into DIR: programs
// (tests/fuzz/fuzz_session.h) that each start both sides anew and then make
// one kind of session datagram and deliver it intact: a valid Init, a
// Response, Data (and its replay), a Cookie (the responder under load, and
// again after its cookie secret changed) and an Unknown (the responder
// restarted); and two that fill the tables: sessions rotating, Inits under
// many names.
// Usage: make_session_seeds DIR (built with the fuzz targets; its output is
// tests/fuzz/corpus/session/).
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "fuzz_session.h"

namespace {

using ratem::fuzz_session::kItself;
using ratem::fuzz_session::kLinkLocal;
using ratem::fuzz_session::kOtherHost;
using ratem::fuzz_session::Program;

constexpr bool kInitiators = false;  // Deliver: the initiator's datagrams
constexpr bool kResponders = true;

// The initiator sends; its Init reaches the responder, which answers.
Program Init() {
  Program p;
  p.Restart(3).Send("hello").Deliver(kInitiators);
  return p;
}
// ... and the Response reaches the initiator, which seals "hello".
Program Response() {
  Program p = Init();
  p.Deliver(kResponders);
  return p;
}
// ... and the Data reaches the responder (delivered), then once more (a
// replay); another plaintext each way, the first answered from within its
// delivery.
Program Data() {
  Program p = Response();
  p.Deliver(kInitiators).Deliver(kInitiators);
  p.Send("\x80 answer me").Deliver(kInitiators).Deliver(kResponders);
  p.Reply("reply").Deliver(kResponders);
  return p;
}
// Inits of two other hosts take the responder's budget below half (4/s,
// three checked at once; 2/s from each source): the initiator's Init, 20 ms
// later (its time must exceed theirs: they are made with its key), gets a
// Cookie, and its Init again, with the cookie's MAC, a Response.
Program Cookie() {
  Program p;
  p.Restart(3).CraftInit(kOtherHost, 7, 0).CraftInit(kOtherHost, 8, 0).CraftInit(kLinkLocal, 9, 0);
  p.Send("hello").Deliver(kInitiators, 0, kItself, 0);
  p.Deliver(kResponders, 0, kItself, 0).Deliver(kInitiators, 0, kItself, 0);
  p.Deliver(kResponders).Deliver(kInitiators);
  // Again 128 s later: the responder's cookie secret has changed.
  p.Tick(255).Tick(255).CraftInit(kOtherHost, 10, 0).CraftInit(kOtherHost, 11, 0);
  p.CraftInit(kLinkLocal, 12, 0).Send("again").Deliver(kInitiators, 0, kItself, 0);
  p.Deliver(kResponders, 0, kItself, 0).Deliver(kInitiators, 0, kItself, 0);
  p.Deliver(kResponders).Deliver(kInitiators);
  return p;
}
// Six handshakes in a row, 0.5 s apart (the initiator starts one every 2
// datagrams; the responder checks 2 a second from a source), each confirmed:
// both sides hold 4 sessions and make room among confirmed ones.
Program Rotation() {
  Program p;
  p.Restart(3);
  for (int round = 0; round < 6; ++round)
    p.Send("a", 25).Deliver(kInitiators).Deliver(kResponders).Deliver(kInitiators);
  return p;
}
// Inits of the key taken under any name, under 9 names, 0.5 s apart from two
// sources (within both rates): the responder forgets the oldest Init time.
Program Names() {
  Program p;
  p.Restart(3);
  for (std::uint8_t n = 0; n < 10; ++n)
    p.CraftNamedInit(n % 2 ? kOtherHost : kLinkLocal, 100u + n, n, 25);
  return p;
}
// After a session, the responder restarts: the initiator's next Data gets an
// Unknown, which starts a new handshake.
Program Unknown() {
  Program p = Data();
  p.Restart(1).Send("lost").Deliver(kInitiators).Deliver(kResponders);
  p.Deliver(kInitiators).Deliver(kResponders).Deliver(kInitiators);
  p.Send("again").Deliver(kInitiators);
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_session_seeds DIR\n");
    return 2;
  }
  const std::vector<std::pair<std::string, Program>> seeds = {
      {"init", Init()},       {"response", Response()}, {"data", Data()},   {"cookie", Cookie()},
      {"unknown", Unknown()}, {"rotation", Rotation()}, {"names", Names()},
  };
  for (const auto& [name, program] : seeds) {
    const std::vector<std::uint8_t>& bytes = program.bytes();
    std::ofstream(std::string(argv[1]) + "/" + name, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  }
  return 0;
}
