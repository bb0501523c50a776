#include "kernel/neighbour_list.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace chute {

bool NeighbourList::moved_too_far(const Discs& d, double length) const {
  if (x0_.size() != d.size()) return true;
  const double limit_sq = 0.25 * skin_ * skin_;
  bool far = false;
  for (std::size_t i = 0; i < d.size(); ++i) far |= moved_beyond(d.x[i], d.y[i], x0_[i], y0_[i], length, limit_sq);
  return far;
}

void NeighbourList::build(const Discs& d, const BedDiscs& bed, double length) {
  const std::size_t n = d.size();
  const double cutoff = reach_ + skin_;
  auto keep_if_within = [&](std::uint32_t a, std::uint32_t b, auto&& keep) {
    std::uint32_t i = std::min(a, b), j = std::max(a, b);  // a bed disc (index >= n) is always j
    double xj, yj, rj;
    if (j < n) {
      xj = d.x[j], yj = d.y[j], rj = d.radius[j];
    } else {
      xj = bed.x[j - n], yj = bed.y[j - n], rj = bed.radius[j - n];
    }
    const double dx = minimum_image(d.x[i] - xj, length), dy = d.y[i] - yj;
    const double within = scale_ * (d.radius[i] + rj) + skin_;
    if (dx * dx + dy * dy < within * within || !std::isfinite(dx + dy)) keep(i, j);
  };
  auto near = [&](std::uint32_t i, std::uint32_t j) { return j - i <= max_lag_; };
  // Two passes over the candidates. The first counts the near flow pairs of each disc i, so
  // that the second puts every pair straight into its place in the list sorted by i (a
  // counting sort: no sort pass, and the list allocated once at its exact size; growing it by
  // push_back would hold up to 1.5 lists during a reallocation). With threads, each visits a
  // range of cells and counts per disc on its own; a disc's pairs found by thread t go after
  // those of threads before it, which is where the serial visit, the ranges in turn, puts them.
  const std::size_t parts = threads_ > 1 && n >= threaded_from_ ? static_cast<std::size_t>(threads_) : 1;
  cells_.build(d, bed, length, cutoff, static_cast<int>(parts));
  const std::vector<std::size_t> ranges = cells_.cell_ranges(parts);
  std::vector<std::vector<std::uint32_t>> count(parts, std::vector<std::uint32_t>(n + 1, 0));
  std::vector<std::size_t> far_count(parts, 0), bed_count(parts, 0);
#pragma omp parallel for num_threads(static_cast<int>(parts)) schedule(static, 1) if (parts > 1)
  for (long t = 0; t < static_cast<long>(parts); ++t) {
    std::uint32_t* mine = count[static_cast<std::size_t>(t)].data();
    std::size_t far = 0, bed_pairs = 0;
    cells_.for_each_candidate_pair_from(ranges[t], ranges[t + 1], [&](std::uint32_t a, std::uint32_t b) {
      keep_if_within(a, b, [&](std::uint32_t i, std::uint32_t j) {
        if (j >= n) ++bed_pairs;
        else if (near(i, j)) ++mine[i];
        else ++far;
      });
    });
    far_count[static_cast<std::size_t>(t)] = far, bed_count[static_cast<std::size_t>(t)] = bed_pairs;
  }
  // count[t][i] becomes where thread t's first pair of disc i goes: a prefix sum over (i, t), in
  // shares of the discs, each share's own total first.
  std::vector<std::size_t> share_start(parts + 1, 0);
  auto share = [&](std::size_t s) { return std::pair{n * s / parts, n * (s + 1) / parts}; };
#pragma omp parallel for num_threads(static_cast<int>(parts)) schedule(static, 1) if (parts > 1)
  for (long s = 0; s < static_cast<long>(parts); ++s) {
    const auto [from, to] = share(static_cast<std::size_t>(s));
    std::size_t sum = 0;
    for (std::size_t i = from; i < to; ++i)
      for (std::size_t t = 0; t < parts; ++t) sum += count[t][i];
    share_start[static_cast<std::size_t>(s) + 1] = sum;
  }
  for (std::size_t s = 0; s < parts; ++s) share_start[s + 1] += share_start[s];
  const std::size_t total = share_start[parts];
#pragma omp parallel for num_threads(static_cast<int>(parts)) schedule(static, 1) if (parts > 1)
  for (long s = 0; s < static_cast<long>(parts); ++s) {
    const auto [from, to] = share(static_cast<std::size_t>(s));
    std::size_t next = share_start[static_cast<std::size_t>(s)];
    for (std::size_t i = from; i < to; ++i)
      for (std::size_t t = 0; t < parts; ++t) {
        const std::uint32_t c = count[t][i];
        count[t][i] = static_cast<std::uint32_t>(next);
        next += c;
      }
  }
  std::vector<CandidatePair>().swap(pairs_);
  std::vector<CandidatePair>().swap(far_pairs_);
  std::vector<CandidatePair>().swap(bed_pairs_);
  pairs_.resize(total);
  std::vector<std::vector<CandidatePair>> far_found(parts), bed_found(parts);
  std::vector<std::uint32_t> lags(parts, 0);
#pragma omp parallel for num_threads(static_cast<int>(parts)) schedule(static, 1) if (parts > 1)
  for (long t = 0; t < static_cast<long>(parts); ++t) {
    const auto me = static_cast<std::size_t>(t);
    std::uint32_t* next = count[me].data();
    std::uint32_t lag = 0;
    far_found[me].reserve(far_count[me]);
    bed_found[me].reserve(bed_count[me]);
    cells_.for_each_candidate_pair_from(ranges[me], ranges[me + 1], [&](std::uint32_t a, std::uint32_t b) {
      keep_if_within(a, b, [&](std::uint32_t i, std::uint32_t j) {
        if (j >= n) {
          bed_found[me].push_back({i, static_cast<std::uint32_t>(j - n)});
        } else if (near(i, j)) {
          pairs_[next[i]++] = {i, j};
          lag = std::max(lag, j - i);
        } else {
          far_found[me].push_back({i, j});
        }
      });
    });
    lags[me] = lag;
  }
  lag_ = *std::max_element(lags.begin(), lags.end());
  for (std::size_t t = 0; t < parts; ++t) {
    far_pairs_.insert(far_pairs_.end(), far_found[t].begin(), far_found[t].end());
    bed_pairs_.insert(bed_pairs_.end(), bed_found[t].begin(), bed_found[t].end());
  }
  // Few (the discs on the bed, the pairs across the seam): a plain sort by (i, j), a total
  // order, so the thread count cannot change the result.
  for (auto* few : {&far_pairs_, &bed_pairs_})
    std::sort(few->begin(), few->end(), [](const CandidatePair& p, const CandidatePair& q) {
      return p.i < q.i || (p.i == q.i && p.j < q.j);
    });
  occupied_cells_ = cells_.occupied_cells();
  cells_ = CellList{};  // freed before the copies below: its 16 B per disc and 24 B per cell are
                        // not needed until the next build
  x0_ = d.x;
  y0_ = d.y;
  ++builds_;
}

void NeighbourList::rebuild_at(const Discs& d, const std::vector<double>& x0, const std::vector<double>& y0,
                               const BedDiscs& bed, double length) {
  Discs at = d;
  at.x = x0;
  at.y = y0;
  build(at, bed, length);
}

bool NeighbourList::update(const Discs& d, const BedDiscs& bed, double length) {
  if (!moved_too_far(d, length)) return false;
  build(d, bed, length);
  return true;
}

}  // namespace chute
