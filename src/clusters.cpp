#include "clusters.hpp"

#include <algorithm>
#include <numeric>

namespace chute {

ClusterTracker::ClusterTracker(double lambda, long min_steps, long check_interval, double chute_length)
    : lambda_(lambda), min_steps_(min_steps), interval_(check_interval), length_(chute_length) {}

void ClusterTracker::check(const Discs& d, long step) {
  const std::size_t n = d.size();
  double r_max = 0;
  for (double r : d.radius) r_max = std::max(r_max, r);
  const double reach_max = lambda_ * r_max;
  found_.clear();
  if (n >= 2) {
    // The cell list needs a chute at least two cells long; a shorter box is searched pairwise.
    auto test = [&](std::size_t i, std::size_t j) {
      const double dx = minimum_image(d.x[i] - d.x[j], length_);
      const double dy = d.y[i] - d.y[j];
      const double reach = 0.5 * lambda_ * (d.radius[i] + d.radius[j]);
      if (dx * dx + dy * dy < reach * reach) {
        const auto a = static_cast<std::uint64_t>(std::min(i, j)), b = static_cast<std::uint64_t>(std::max(i, j));
        found_.push_back((a << 32) | b);
      }
    };
    if (length_ >= 2.0 * reach_max) {
      cells_.build(d, BedDiscs{}, length_, reach_max);
      cells_.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) { test(a, b); });
    } else {
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j) test(i, j);
    }
  }
  std::sort(found_.begin(), found_.end());
  // Merge with the previous check: a pair keeps its start only if it was near at the previous
  // check too (a run of checks is unbroken); otherwise its run starts now.
  scratch_.clear();
  scratch_.reserve(found_.size());
  const bool consecutive = step - last_step_ == interval_;
  auto old = pairs_.begin();
  for (std::uint64_t key : found_) {
    while (old != pairs_.end() && old->key < key) ++old;
    const bool continues = consecutive && old != pairs_.end() && old->key == key;
    scratch_.push_back({key, continues ? old->first_step : step});
  }
  pairs_.swap(scratch_);
  last_step_ = step;
}

ClusterLabels ClusterTracker::labels(std::size_t n) const {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> links;
  for (const NearPair& p : pairs_)
    if (linked(p)) links.emplace_back(static_cast<std::uint32_t>(p.key >> 32), static_cast<std::uint32_t>(p.key & 0xffffffffu));
  return label_clusters(n, links);
}

ClusterLabels label_clusters(std::size_t n, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& links) {
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  auto root = [&](std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (const auto& [a, b] : links) {
    const std::uint32_t ra = root(a), rb = root(b);
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);  // the root is the smallest member
  }
  ClusterLabels out;
  out.cluster_id.assign(n, -1);
  out.in_cluster.assign(n, 0);
  std::vector<std::int64_t> component_size(n, 0);
  for (std::uint32_t i = 0; i < n; ++i) ++component_size[root(i)];
  std::vector<std::int32_t> index_of_root(n, -1);
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t r = root(i);
    if (component_size[r] < 2) continue;
    if (index_of_root[r] < 0) {
      index_of_root[r] = static_cast<std::int32_t>(out.sizes.size());
      out.sizes.push_back(component_size[r]);
    }
    out.cluster_id[i] = index_of_root[r];
    out.in_cluster[i] = 1;
  }
  return out;
}

}  // namespace chute
