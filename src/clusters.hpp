#pragma once
// Clusters ("blocks", paper section 3.2): two discs are linked while their centres have stayed
// within lambda R of each other for at least `min_steps` consecutive steps; a cluster is a
// connected component (two or more discs) of linked discs. For unequal radii the reach is
// lambda (r_i + r_j) / 2, which is the paper's lambda R for equal discs.
//
// Cost: each check finds the near pairs with a cell list of cell size lambda r_max and merges
// them with the previous check's sorted pair list, so work and memory scale with the number of
// near pairs, not with N^2.

#include <cstdint>
#include <vector>

#include "cell_list.hpp"
#include "discs.hpp"

namespace chute {

struct NearPair {
  std::uint64_t key;     // i * 2^32 + j with i < j
  long first_step;       // first check of the current unbroken run of checks with the pair near
};

struct ClusterLabels {
  std::vector<std::int32_t> cluster_id;  // per disc: cluster index, or -1 when in no cluster
  std::vector<std::int64_t> sizes;       // sizes[c] = number of discs in cluster c (>= 2)
  std::vector<std::uint8_t> in_cluster;  // per disc: 1 if cluster_id >= 0
};

class ClusterTracker {
 public:
  // check_interval: steps between checks; the pair tracking assumes a pair that was near at
  // two consecutive checks stayed near in between (exact for check_interval 1).
  ClusterTracker(double lambda, long min_steps, long check_interval, double chute_length);

  // Checks which pairs are near at `step` (call at every multiple of check_interval).
  void check(const Discs& d, long step);

  // A pair near since check s0 and still near at the last check s has been near for
  // s - s0 + check_interval consecutive steps; linked when that reaches min_steps.
  bool linked(const NearPair& p) const { return last_step_ - p.first_step + interval_ >= min_steps_; }
  const std::vector<NearPair>& near_pairs() const { return pairs_; }

  ClusterLabels labels(std::size_t n) const;

  double lambda() const { return lambda_; }
  long min_steps() const { return min_steps_; }
  long check_interval() const { return interval_; }

 private:
  double lambda_;
  long min_steps_, interval_;
  double length_;
  long last_step_ = 0;
  CellList cells_;
  std::vector<NearPair> pairs_, scratch_;
  std::vector<std::uint64_t> found_;
};

// Connected components of the linked pairs (union-find); clusters numbered by smallest member.
ClusterLabels label_clusters(std::size_t n, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& links);

}  // namespace chute
