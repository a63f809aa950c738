#pragma once

// The storage of a TemporalMap: a pool of slots with a least-recently-used
// list, one per kind (receptors, internal edges, cross edges). The slots it
// holds are in mapping/map_internal.h.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace ratem::mapping::detail {

// No slot.
inline constexpr std::uint32_t kNoSlot = 0xFFFFFFFFu;

// Values of T in slots whose index is stable while the value lives. The live
// slots form a list from the least to the most recently used: Take puts a
// slot at its most recent end, Touch moves one there, Free takes it out.
// Take reuses the slot freed last (last in, first out), else adds one at the
// end. A reused slot keeps the value it held (its vectors keep their
// capacity): the caller sets every field it reads.
template <typename T>
class SlotPool {
 public:
  // A live slot at the most recently used end.
  std::uint32_t Take() {
    std::uint32_t i;
    if (!free_.empty()) {
      i = free_.back();
      free_.pop_back();
    } else {
      i = static_cast<std::uint32_t>(slots_.size());
      slots_.emplace_back();
    }
    Slot& s = slots_[i];
    s.alive = true;
    s.prev = tail_;
    s.next = kNoSlot;
    if (tail_ != kNoSlot)
      slots_[tail_].next = i;
    else
      head_ = i;
    tail_ = i;
    ++live_;
    return i;
  }

  // Frees live slot `i`: it leaves the list and is the next one Take reuses.
  void Free(std::uint32_t i) {
    Unlink(i);
    slots_[i].alive = false;
    free_.push_back(i);
    --live_;
  }

  // Moves live slot `i` to the most recently used end.
  void Touch(std::uint32_t i) {
    if (tail_ == i)
      return;
    Unlink(i);
    Slot& s = slots_[i];
    s.prev = tail_;
    s.next = kNoSlot;
    slots_[tail_].next = i;  // the list holds another slot: tail_ is one
    tail_ = i;
  }

  T& operator[](std::uint32_t i) { return slots_[i].value; }
  const T& operator[](std::uint32_t i) const { return slots_[i].value; }

  // Whether `i` names a live slot (any index may be asked).
  bool alive(std::uint32_t i) const { return i < slots_.size() && slots_[i].alive; }
  // The live slots.
  std::size_t size() const { return live_; }
  // One past the largest index given out.
  std::size_t end() const { return slots_.size(); }
  void reserve(std::size_t n) { slots_.reserve(n); }

  // The least recently used live slot, kNoSlot when none.
  std::uint32_t oldest() const { return head_; }
  // The live slot used next after `i`, kNoSlot after the most recent.
  std::uint32_t newer(std::uint32_t i) const { return slots_[i].next; }

 private:
  struct Slot {
    T value{};
    std::uint32_t prev = kNoSlot;
    std::uint32_t next = kNoSlot;
    bool alive = false;
  };

  void Unlink(std::uint32_t i) {
    Slot& s = slots_[i];
    if (s.prev != kNoSlot)
      slots_[s.prev].next = s.next;
    else
      head_ = s.next;
    if (s.next != kNoSlot)
      slots_[s.next].prev = s.prev;
    else
      tail_ = s.prev;
    s.prev = kNoSlot;
    s.next = kNoSlot;
  }

  std::vector<Slot> slots_;
  std::vector<std::uint32_t> free_;
  std::uint32_t head_ = kNoSlot;  // least recently used
  std::uint32_t tail_ = kNoSlot;  // most recently used
  std::size_t live_ = 0;
};

}  // namespace ratem::mapping::detail
