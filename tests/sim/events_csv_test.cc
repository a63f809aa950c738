#include "sim/events_csv.h"

#include <gtest/gtest.h>

#include <sstream>

namespace ratem::sim {
namespace {

EventStream Read(const std::string& text) {
  std::istringstream in(text);
  return ReadEventsCsv(in, "ev.csv");
}

// Expects the text to be rejected with a message naming ev.csv:`line`.
void ExpectError(const std::string& text, int line, const std::string& part) {
  try {
    Read(text);
    ADD_FAILURE() << "accepted: " << text;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("ev.csv:" + std::to_string(line) + ":"), std::string::npos) << what;
    EXPECT_NE(what.find(part), std::string::npos) << what;
  }
}

TEST(EventsCsvTest, ReadsAnyNumberOfModalities) {
  const EventStream s =
      Read("t,modality,event\n0.0,laser,3\n0.5,sonar,1\n0.5,laser,4\r\n2,ext,0\n");
  ASSERT_EQ(s.modalities, (std::vector<std::string>{"laser", "sonar", "ext"}));
  ASSERT_EQ(s.events.size(), 4u);
  EXPECT_EQ(s.events[1].modality, 1u);
  EXPECT_EQ(s.events[2].event, 4);
  EXPECT_DOUBLE_EQ(s.events[3].t, 2.0);
}

TEST(EventsCsvTest, RoundTrips) {
  ScenarioOptions o;
  o.scenario = "bifurcation";
  o.events = 50;
  const EventStream s = MakeScenario(o);
  std::ostringstream out;
  WriteEventsCsv(s, out);
  const EventStream back = Read(out.str());
  ASSERT_EQ(back.events.size(), s.events.size());
  EXPECT_EQ(back.modalities, s.modalities);
  for (std::size_t i = 0; i < s.events.size(); ++i) {
    EXPECT_NEAR(back.events[i].t, s.events[i].t, 1e-6);
    EXPECT_EQ(back.events[i].event, s.events[i].event);
  }
}

TEST(EventsCsvTest, BadInputNamesFileAndLine) {
  ExpectError("", 1, "header");
  ExpectError("time,mod,ev\n", 1, "header");
  ExpectError("t,modality,event\n0,a,1\n1,a\n", 3, "3 columns");
  ExpectError("t,modality,event\n0,a,1\nx,a,1\n", 3, "time");
  ExpectError("t,modality,event\n0,a,1\ninf,a,1\n", 3, "time");
  ExpectError("t,modality,event\n1,a,1\n0.5,a,2\n", 3, "time order");
  ExpectError("t,modality,event\n0,a,one\n", 2, "non-negative integer");
  ExpectError("t,modality,event\n0,a,-1\n", 2, "non-negative integer");
  ExpectError("t,modality,event\n0,a,1.5\n", 2, "non-negative integer");
  ExpectError("t,modality,event\n0,,1\n", 2, "modality");
  ExpectError("t,modality,event\n0,bad name,1\n", 2, "modality");
  ExpectError("t,modality,event\n", 1, "no events");
}

TEST(EventsCsvTest, MissingFileIsNamed) {
  try {
    ReadEventsCsvFile("/nonexistent/ev.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ev.csv"), std::string::npos);
  }
}

TEST(ScenarioTest, InvalidOptionsNameTheFlag) {
  ScenarioOptions o;
  o.scenario = "chaotic";
  EXPECT_THROW(MakeScenario(o), std::invalid_argument);
  o.scenario = "random";
  o.interval = 0.0;
  try {
    MakeScenario(o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--interval"), std::string::npos);
  }
}

TEST(ScenarioTest, ScenariosHaveTheirShape) {
  ScenarioOptions o;
  o.events = 500;
  o.scenario = "random";
  const EventStream r = MakeScenario(o);
  for (std::size_t i = 1; i < r.events.size(); ++i) {
    EXPECT_NE(r.events[i].event, r.events[i - 1].event);
    EXPECT_LT(r.events[i].event, 10);
    const double step = r.events[i].t - r.events[i - 1].t;
    EXPECT_GE(step, 0.95 - 1e-9);
    EXPECT_LE(step, 1.05 + 1e-9);
  }
  o.scenario = "bifurcation";
  const EventStream b = MakeScenario(o);
  ASSERT_EQ(b.modalities.size(), 2u);
  std::vector<TimedEvent> a_events, b_events;
  for (const TimedEvent& e : b.events)
    (e.modality == 0 ? a_events : b_events).push_back(e);
  ASSERT_EQ(a_events.size(), b_events.size());
  std::size_t tens = 0;
  for (std::size_t i = 0; i < a_events.size(); ++i) {
    EXPECT_EQ(a_events[i].event, b_events[i].event);
    EXPECT_NEAR(b_events[i].t - a_events[i].t, 0.3, 1e-9);
    if (i % 10 == 5) {
      EXPECT_TRUE(a_events[i].event == 5 || a_events[i].event == 10);
      tens += a_events[i].event == 10 ? 1 : 0;
    } else {
      EXPECT_EQ(a_events[i].event, static_cast<mapping::EventId>(i % 10));
    }
  }
  EXPECT_GT(tens, 15u);
  EXPECT_LT(tens, 35u);
}

}  // namespace
}  // namespace ratem::sim
