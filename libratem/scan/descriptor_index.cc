#include "scan/descriptor_index.h"

#include <algorithm>
#include <nanoflann.hpp>

namespace ratem::scan {
namespace {

constexpr std::size_t kMinRebuild = 32;

struct Points {
  const std::vector<Descriptor>* descriptors;
  std::size_t kdtree_get_point_count() const { return descriptors->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*descriptors)[i][dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

float Distance2(const Descriptor& a, const Descriptor& b) {
  float sum = 0.0F;
  for (std::size_t i = 0; i < kDescriptorSize; ++i)
    sum += (a[i] - b[i]) * (a[i] - b[i]);
  return sum;
}

}  // namespace

struct DescriptorIndex::Tree {
  using Kd =
      nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Points>, Points,
                                          static_cast<int>(kDescriptorSize), std::uint32_t>;
  explicit Tree(std::vector<Descriptor> d)
      : descriptors(std::move(d)),
        points{&descriptors},
        kd(static_cast<int>(kDescriptorSize), points,
           nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    kd.buildIndex();
  }
  std::vector<Descriptor> descriptors;
  Points points;
  Kd kd;
};

DescriptorIndex::DescriptorIndex() = default;
DescriptorIndex::~DescriptorIndex() = default;
DescriptorIndex::DescriptorIndex(DescriptorIndex&&) noexcept = default;
DescriptorIndex& DescriptorIndex::operator=(DescriptorIndex&&) noexcept = default;

void DescriptorIndex::Add(std::uint64_t id, const Descriptor& d) {
  live_.emplace(id, d);
  removed_.erase(id);
  pending_.push_back(id);
  if (pending_.size() + removed_.size() > std::max(kMinRebuild, built_ids_.size() / 4))
    Rebuild();
}

void DescriptorIndex::Remove(std::uint64_t id) {
  if (live_.erase(id) == 0)
    return;
  const auto pending = std::find(pending_.begin(), pending_.end(), id);
  if (pending != pending_.end()) {
    pending_.erase(pending);
    return;
  }
  removed_.insert(id);
  if (pending_.size() + removed_.size() > std::max(kMinRebuild, built_ids_.size() / 4))
    Rebuild();
}

void DescriptorIndex::Rebuild() {
  built_ids_.clear();
  built_ids_.reserve(live_.size());
  for (const auto& entry : live_)
    built_ids_.push_back(entry.first);
  std::sort(built_ids_.begin(), built_ids_.end());  // the tree does not depend on hash order
  std::vector<Descriptor> built;
  built.reserve(built_ids_.size());
  for (const std::uint64_t id : built_ids_)
    built.push_back(live_.at(id));
  tree_.reset();
  if (!built.empty())
    tree_ = std::make_unique<Tree>(std::move(built));
  pending_.clear();
  removed_.clear();
  ++builds_;
}

void DescriptorIndex::Nearest(const Descriptor& d, std::size_t k, std::vector<std::uint64_t>* out) {
  out->clear();
  found_.clear();
  if (k == 0)
    return;
  if (tree_) {
    const std::size_t want = std::min(built_ids_.size(), k + removed_.size());
    indices_.resize(want);
    distances_.resize(want);
    nanoflann::KNNResultSet<float, std::uint32_t> result(want);
    result.init(indices_.data(), distances_.data());
    tree_->kd.findNeighbors(result, d.data(), nanoflann::SearchParams());
    for (std::size_t i = 0; i < result.size(); ++i) {
      const std::uint64_t id = built_ids_[indices_[i]];
      // Scored again as the pending ones are, so that the order does not
      // depend on which entries the last build held.
      if (!removed_.contains(id))
        found_.emplace_back(Distance2(live_.at(id), d), id);
    }
  }
  for (const std::uint64_t id : pending_)
    found_.emplace_back(Distance2(live_.at(id), d), id);
  std::sort(found_.begin(), found_.end());
  for (std::size_t i = 0; i < found_.size() && i < k; ++i)
    out->push_back(found_[i].second);
}

}  // namespace ratem::scan
