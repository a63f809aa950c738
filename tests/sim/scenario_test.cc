#include "sim/scenario.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace ratem::sim {
namespace {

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
