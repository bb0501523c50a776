#pragma once
// Clusters ("blocks", paper section 3.2): two discs are linked while their centres have stayed
// within lambda R of each other for at least `min_steps` consecutive steps; a cluster is a
// connected component (two or more discs) of linked discs. For unequal radii the reach is
// lambda (r_i + r_j) / 2, which is the paper's lambda R for equal discs.
//
// Cost: the candidate pairs come from a Verlet list with a skin (neighbour_list.hpp) kept within
// lambda (r_i + r_j)/2 + skin; a check is one pass over that list, and the runs of the pairs
// are carried over (by a sorted merge) only when the list is rebuilt. Work and memory scale
// with the number of near pairs, not with N^2.

#include <algorithm>
#include <cstdint>
#include <vector>

#include "core/discs.hpp"
#include "kernel/neighbour_list.hpp"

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
  bool linked(long first_step) const { return first_step >= 0 && last_step_ - first_step + interval_ >= min_steps_; }
  bool linked(const NearPair& p) const { return linked(p.first_step); }
  std::vector<NearPair> near_pairs() const;  // the pairs near at the last check, sorted by key

  ClusterLabels labels(std::size_t n) const;

  double lambda() const { return lambda_; }
  long min_steps() const { return min_steps_; }
  long check_interval() const { return interval_; }

 private:
  static std::uint64_t key_of(const CandidatePair& p) {
    const std::uint64_t a = std::min(p.i, p.j), b = std::max(p.i, p.j);
    return (a << 32) | b;
  }

  double lambda_;
  long min_steps_, interval_;
  double length_;
  long last_step_ = 0;
  NeighbourList list_;
  std::vector<long> first_step_;  // per list pair: start of its run of near checks, -1 if not near
  std::vector<NearPair> carried_; // near pairs across a rebuild, sorted by key
};

// Connected components of the linked pairs (union-find); clusters numbered by smallest member.
ClusterLabels label_clusters(std::size_t n, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& links);

}  // namespace chute
