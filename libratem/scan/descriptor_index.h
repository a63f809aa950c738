#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "scan/matcher.h"

namespace ratem::scan {

// The cells nearest to a descriptor, for the candidates of a match: a k-d
// tree (nanoflann) over the descriptors as last built, the descriptors added
// since then searched one by one, and removed ones skipped until the next
// build. The tree is rebuilt when the added and removed since its build
// exceed a quarter of it (at least 32), so a query costs O(log n) plus at
// most a quarter of n, and memory stays proportional to the live entries.
class DescriptorIndex {
 public:
  DescriptorIndex();
  ~DescriptorIndex();
  DescriptorIndex(DescriptorIndex&&) noexcept;
  DescriptorIndex& operator=(DescriptorIndex&&) noexcept;

  // Adds `id` (not present) with descriptor `d`.
  void Add(std::uint64_t id, const Descriptor& d);
  // Removes `id`; nothing if absent.
  void Remove(std::uint64_t id);
  // Up to `k` ids nearest to `d` (Euclidean), nearest first, into *out.
  void Nearest(const Descriptor& d, std::size_t k, std::vector<std::uint64_t>* out);
  std::size_t size() const { return live_.size(); }
  // Builds of the tree so far.
  std::uint64_t builds() const { return builds_; }

 private:
  struct Tree;
  void Rebuild();

  std::unordered_map<std::uint64_t, Descriptor> live_;
  std::vector<std::uint64_t> built_ids_;       // the ids of the tree's descriptors, in its order
  std::unique_ptr<Tree> tree_;                 // owns the descriptors it was built over
  std::vector<std::uint64_t> pending_;         // live ids added since the build
  std::unordered_set<std::uint64_t> removed_;  // ids in the tree no longer live
  std::vector<std::pair<float, std::uint64_t>> found_;
  std::vector<std::uint32_t> indices_;
  std::vector<float> distances_;
  std::uint64_t builds_ = 0;
};

}  // namespace ratem::scan
