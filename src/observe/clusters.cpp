#include "observe/clusters.hpp"

#include <algorithm>
#include <numeric>

namespace chute {

ClusterTracker::ClusterTracker(double lambda, long min_steps, long check_interval, double chute_length)
    : lambda_(lambda), min_steps_(min_steps), interval_(check_interval), length_(chute_length) {}

std::vector<NearPair> ClusterTracker::near_pairs() const {
  std::vector<NearPair> out;
  const std::vector<CandidatePair>& pairs = list_.pairs();
  for (std::size_t q = 0; q < pairs.size() && q < first_step_.size(); ++q)
    if (first_step_[q] >= 0) out.push_back({key_of(pairs[q]), first_step_[q]});
  std::sort(out.begin(), out.end(), [](const NearPair& a, const NearPair& b) { return a.key < b.key; });
  return out;
}

void ClusterTracker::check(const Discs& d, long step) {
  const std::size_t n = d.size();
  if (n < 2) {
    last_step_ = step;
    return;
  }
  if (list_.pairs().empty() && list_.builds() == 0) {
    double r_max = 0;
    for (double r : d.radius) r_max = std::max(r_max, r);
    const double reach = lambda_ * r_max;  // the largest lambda (r_i + r_j) / 2
    list_ = NeighbourList(reach, 0.1 * reach, 0.5 * lambda_);
  }
  // A rebuild reorders the pairs: carry the runs of the pairs near at the last check over to it.
  const bool rebuild = list_.moved_too_far(d, length_);
  if (rebuild) carried_ = near_pairs();
  list_.update(d, BedDiscs{}, length_);
  const std::vector<CandidatePair>& pairs = list_.pairs();
  if (rebuild) {
    first_step_.assign(pairs.size(), -1);
    for (std::size_t q = 0; q < pairs.size(); ++q) {
      const std::uint64_t key = key_of(pairs[q]);
      const auto it = std::lower_bound(carried_.begin(), carried_.end(), key,
                                       [](const NearPair& p, std::uint64_t k) { return p.key < k; });
      if (it != carried_.end() && it->key == key) first_step_[q] = it->first_step;
    }
  }
  // A pair keeps its start only if it was near at the previous check too (an unbroken run).
  const bool consecutive = step - last_step_ == interval_;
  for (std::size_t q = 0; q < pairs.size(); ++q) {
    const std::size_t i = pairs[q].i, j = pairs[q].j;
    double dx = d.x[i] - d.x[j];
    dx = minimum_image(dx, length_);
    const double dy = d.y[i] - d.y[j];
    const double reach = 0.5 * lambda_ * (d.radius[i] + d.radius[j]);
    const bool near = dx * dx + dy * dy < reach * reach;
    if (!near) first_step_[q] = -1;
    else if (!consecutive || first_step_[q] < 0) first_step_[q] = step;
  }
  last_step_ = step;
}

ClusterLabels ClusterTracker::labels(std::size_t n) const {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> links;
  const std::vector<CandidatePair>& pairs = list_.pairs();
  for (std::size_t q = 0; q < pairs.size() && q < first_step_.size(); ++q)
    if (linked(first_step_[q])) links.emplace_back(pairs[q].i, pairs[q].j);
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
