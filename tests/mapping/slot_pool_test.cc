#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "mapping/map_storage.h"

namespace {

using ratem::mapping::detail::kNoSlot;
using ratem::mapping::detail::SlotPool;

// The live slots from the least to the most recently used.
template <typename T>
std::vector<std::uint32_t> Order(const SlotPool<T>& pool) {
  std::vector<std::uint32_t> order;
  for (std::uint32_t i = pool.oldest(); i != kNoSlot; i = pool.newer(i))
    order.push_back(i);
  return order;
}

TEST(SlotPool, EmptyHasNoSlots) {
  const SlotPool<int> pool;
  EXPECT_EQ(pool.size(), 0u);
  EXPECT_EQ(pool.end(), 0u);
  EXPECT_EQ(pool.oldest(), kNoSlot);
  EXPECT_FALSE(pool.alive(0));
  EXPECT_FALSE(pool.alive(kNoSlot));
}

TEST(SlotPool, TakeAddsSlotsAtTheRecentEnd) {
  SlotPool<int> pool;
  EXPECT_EQ(pool.Take(), 0u);
  EXPECT_EQ(pool.Take(), 1u);
  EXPECT_EQ(pool.Take(), 2u);
  EXPECT_EQ(pool.size(), 3u);
  EXPECT_EQ(pool.end(), 3u);
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_TRUE(pool.alive(1));
  EXPECT_FALSE(pool.alive(3));
}

TEST(SlotPool, TouchMakesASlotTheMostRecent) {
  SlotPool<int> pool;
  for (int i = 0; i < 4; ++i)
    pool.Take();
  pool.Touch(0);
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{1, 2, 3, 0}));
  pool.Touch(2);
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{1, 3, 0, 2}));
  pool.Touch(2);  // already the most recent
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{1, 3, 0, 2}));
  EXPECT_EQ(pool.oldest(), 1u);
}

TEST(SlotPool, TouchOfTheOnlySlotKeepsIt) {
  SlotPool<int> pool;
  pool.Take();
  pool.Touch(0);
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{0}));
}

TEST(SlotPool, FreeRemovesFromAnyPlaceInTheList) {
  SlotPool<int> pool;
  for (int i = 0; i < 5; ++i)
    pool.Take();
  pool.Free(2);  // middle
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{0, 1, 3, 4}));
  pool.Free(0);  // oldest
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{1, 3, 4}));
  pool.Free(4);  // most recent
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{1, 3}));
  EXPECT_EQ(pool.size(), 2u);
  EXPECT_EQ(pool.end(), 5u);
  EXPECT_FALSE(pool.alive(2));
  EXPECT_TRUE(pool.alive(3));
  pool.Free(1);
  pool.Free(3);
  EXPECT_EQ(pool.size(), 0u);
  EXPECT_EQ(pool.oldest(), kNoSlot);
}

TEST(SlotPool, TakeReusesTheSlotFreedLast) {
  SlotPool<int> pool;
  for (int i = 0; i < 4; ++i)
    pool.Take();
  pool.Free(1);
  pool.Free(3);
  EXPECT_EQ(pool.Take(), 3u);
  EXPECT_EQ(pool.Take(), 1u);
  EXPECT_EQ(pool.Take(), 4u);  // no free slot left: a new one
  // A reused slot is the most recently used.
  EXPECT_EQ(Order(pool), (std::vector<std::uint32_t>{0, 2, 3, 1, 4}));
}

TEST(SlotPool, ReusedSlotKeepsItsValue) {
  SlotPool<std::vector<int>> pool;
  const std::uint32_t i = pool.Take();
  pool[i].assign(100, 7);
  pool.Free(i);
  ASSERT_EQ(pool.Take(), i);
  EXPECT_EQ(pool[i].size(), 100u);
  EXPECT_GE(pool[i].capacity(), 100u);
}

TEST(SlotPool, EvictingTheOldestUnderACapKeepsTheRecent) {
  // The use a budget makes of it: past `cap` slots, the least recently used go.
  constexpr std::size_t cap = 3;
  SlotPool<std::string> pool;
  std::vector<std::string> evicted;
  const auto add = [&](const std::string& name) {
    pool[pool.Take()] = name;
    while (pool.size() > cap) {
      const std::uint32_t oldest = pool.oldest();
      evicted.push_back(pool[oldest]);
      pool.Free(oldest);
    }
  };
  add("a");
  add("b");
  add("c");
  pool.Touch(0);  // "a" is used again
  add("d");       // evicts "b"
  add("e");       // evicts "c"
  EXPECT_EQ(evicted, (std::vector<std::string>{"b", "c"}));
  std::vector<std::string> kept;
  for (std::uint32_t i = pool.oldest(); i != kNoSlot; i = pool.newer(i))
    kept.push_back(pool[i]);
  EXPECT_EQ(kept, (std::vector<std::string>{"a", "d", "e"}));
  // A slot is taken before the oldest goes: cap + 1 slots, freed ones reused.
  EXPECT_EQ(pool.end(), cap + 1);
}

TEST(SlotPool, IndexIsStableWhileTheSlotLives) {
  SlotPool<int> pool;
  const std::uint32_t first = pool.Take();
  pool[first] = 42;
  for (int i = 0; i < 1000; ++i)
    pool[pool.Take()] = i;
  EXPECT_EQ(pool[first], 42);
  EXPECT_EQ(pool.oldest(), first);
}

}  // namespace
