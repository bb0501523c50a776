#include "kernel/cell_list.hpp"

#include <array>
#include <cmath>
#include <omp.h>
#include <limits>

namespace chute {

namespace {
// Rows beyond +-2^40 cells are merged: a disc that far away interacts with nothing anyway, and
// the clamp keeps the row index exact. Non-finite heights land in one sentinel row far away.
std::int64_t row_of(double y, double cell_size) {
  constexpr double kLimit = 1099511627776.0;  // 2^40
  const double r = std::floor(y / cell_size);
  if (!(r == r)) return std::numeric_limits<std::int64_t>::max() / 2;
  return static_cast<std::int64_t>(std::clamp(r, -kLimit, kLimit));
}
}  // namespace

void CellList::build(const Discs& flow, const BedDiscs& bed, double length, double cell_size, int threads) {
  const auto fit = static_cast<std::int32_t>(std::floor(length / cell_size));
  columns_ = fit >= 3 ? fit : 1;
  const double column_width = length / columns_;
  n_flow_ = static_cast<std::uint32_t>(flow.size());
  entries_.resize(flow.size() + bed.size());
  auto column_of = [&](double x) {
    double c = std::floor(x / column_width);
    if (!(c == c)) c = 0;
    auto ci = static_cast<std::int64_t>(std::fmod(c, static_cast<double>(columns_)));
    if (ci < 0) ci += columns_;
    return static_cast<std::int32_t>(ci);
  };
  const auto n = static_cast<long>(flow.size());
  const auto all = static_cast<long>(entries_.size());
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
  for (long e = 0; e < all; ++e) {
    const auto i = static_cast<std::size_t>(e);
    if (e < n)
      entries_[i] = {row_of(flow.y[i], cell_size), column_of(flow.x[i]), static_cast<std::uint32_t>(i)};
    else
      entries_[i] = {row_of(bed.y[i - flow.size()], cell_size), column_of(bed.x[i - flow.size()]),
                     static_cast<std::uint32_t>(i)};
  }
  sort_entries(threads);
  index_cells(threads);
}

// One sorted run per thread, then the runs merged pairwise, each merge cut into one piece per
// thread where the merge path crosses the output's share boundaries. No two entries compare
// equal, so the pieces join into the one sorted order.
void CellList::sort_entries(int threads) {
  const std::size_t total = entries_.size();
  const std::size_t parts = threads > 1 && total >= 2 * static_cast<std::size_t>(threads) ? static_cast<std::size_t>(threads) : 1;
  if (parts == 1) {
    std::sort(entries_.begin(), entries_.end());
    return;
  }
  std::vector<std::size_t> run_start(parts + 1);
  for (std::size_t t = 0; t <= parts; ++t) run_start[t] = total * t / parts;
#pragma omp parallel for num_threads(threads) schedule(static, 1)
  for (long t = 0; t < static_cast<long>(parts); ++t)
    std::sort(entries_.begin() + static_cast<long>(run_start[t]), entries_.begin() + static_cast<long>(run_start[t + 1]));
  std::vector<Entry> merged(total);
  while (run_start.size() > 2) {
    std::vector<std::size_t> next_start;
    std::vector<std::array<std::size_t, 3>> merges;  // first run's start, second's start, its end
    for (std::size_t r = 0; r + 1 < run_start.size(); r += 2) {
      next_start.push_back(run_start[r]);
      const std::size_t end = r + 2 < run_start.size() ? run_start[r + 2] : run_start[r + 1];  // a lone last run: copied
      merges.push_back({run_start[r], run_start[r + 1], end});
    }
    next_start.push_back(total);
    const Entry* src = entries_.data();
    Entry* out = merged.data();
#pragma omp parallel for num_threads(threads) schedule(static, 1) collapse(2)
    for (long m = 0; m < static_cast<long>(merges.size()); ++m)
      for (long piece = 0; piece < static_cast<long>(parts); ++piece) {
        const auto [a0, b0, end] = merges[static_cast<std::size_t>(m)];
        const std::size_t a_len = b0 - a0, b_len = end - b0, len = end - a0;
        // Output positions [k0, k1) of this merge: how many of them come from the first run.
        auto from_first = [&](std::size_t k) {
          std::size_t lo = k > b_len ? k - b_len : 0, hi = std::min(k, a_len);
          while (lo < hi) {  // the first i with src[a0 + i] after src[b0 + k - i - 1]
            const std::size_t i = (lo + hi) / 2;
            if (src[b0 + (k - i - 1)] < src[a0 + i]) hi = i;
            else lo = i + 1;
          }
          return lo;
        };
        const std::size_t k0 = len * static_cast<std::size_t>(piece) / parts;
        const std::size_t k1 = len * static_cast<std::size_t>(piece + 1) / parts;
        const std::size_t i0 = from_first(k0), i1 = from_first(k1);
        std::merge(src + a0 + i0, src + a0 + i1, src + b0 + (k0 - i0), src + b0 + (k1 - i1), out + a0 + k0);
      }
    entries_.swap(merged);
    run_start.swap(next_start);
  }
}

// The occupied cells in entry order: each thread finds the cells starting in its share of the
// entries, and writes them after the counts of the shares before it.
void CellList::index_cells(int threads) {
  const std::size_t total = entries_.size();
  auto new_cell = [&](std::size_t p) {
    return p == 0 || entries_[p - 1].row != entries_[p].row || entries_[p - 1].column != entries_[p].column;
  };
  std::vector<std::size_t> first_cell;
  cells_.clear();
#pragma omp parallel num_threads(threads) if (threads > 1)
  {
    const auto parts = static_cast<std::size_t>(omp_get_num_threads());
    const auto me = static_cast<std::size_t>(omp_get_thread_num());
#pragma omp single
    first_cell.assign(parts + 1, 0);
    const std::size_t from = total * me / parts, to = total * (me + 1) / parts;
    std::size_t count = 0;
    for (std::size_t p = from; p < to; ++p) count += new_cell(p) ? 1 : 0;
    first_cell[me + 1] = count;
#pragma omp barrier
#pragma omp single
    {
      for (std::size_t t = 0; t < parts; ++t) first_cell[t + 1] += first_cell[t];
      cells_.resize(first_cell[parts]);  // exactly: growing by push_back would briefly hold 1.5 times the cells
    }
    std::size_t k = first_cell[me];
    for (std::size_t p = from; p < to; ++p)
      if (new_cell(p)) cells_[k++] = {entries_[p].row, entries_[p].column, static_cast<std::uint32_t>(p), 0};
#pragma omp barrier
#pragma omp for schedule(static)
    for (long c = 0; c < static_cast<long>(cells_.size()); ++c) {
      const auto cell = static_cast<std::size_t>(c);
      cells_[cell].end = cell + 1 < cells_.size() ? cells_[cell + 1].begin : static_cast<std::uint32_t>(total);
    }
  }
}

std::vector<std::size_t> CellList::cell_ranges(std::size_t parts) const {
  std::vector<std::size_t> first(parts + 1, cells_.size());
  first[0] = 0;
  std::size_t part = 1;
  for (std::size_t k = 0; k < cells_.size() && part < parts; ++k)
    while (part < parts && cells_[k].begin >= entries_.size() * part / parts) first[part++] = k;
  return first;
}

}  // namespace chute
