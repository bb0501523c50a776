#include "kernel/cell_list.hpp"

#include <cmath>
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

void CellList::build(const Discs& flow, const BedDiscs& bed, double length, double cell_size) {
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
  for (std::size_t i = 0; i < flow.size(); ++i)
    entries_[i] = {row_of(flow.y[i], cell_size), column_of(flow.x[i]), static_cast<std::uint32_t>(i)};
  for (std::size_t k = 0; k < bed.size(); ++k)
    entries_[flow.size() + k] = {row_of(bed.y[k], cell_size), column_of(bed.x[k]),
                                 static_cast<std::uint32_t>(flow.size() + k)};
  std::sort(entries_.begin(), entries_.end(), [](const Entry& a, const Entry& b) {
    if (a.row != b.row) return a.row < b.row;
    if (a.column != b.column) return a.column < b.column;
    return a.entity < b.entity;
  });
  auto new_cell = [&](std::uint32_t p) {
    return p == 0 || entries_[p - 1].row != entries_[p].row || entries_[p - 1].column != entries_[p].column;
  };
  std::size_t count = 0;
  for (std::uint32_t p = 0; p < entries_.size(); ++p) count += new_cell(p) ? 1 : 0;
  cells_.clear();
  cells_.reserve(count);  // exactly: growing by push_back would briefly hold 1.5 times the cells
  for (std::uint32_t p = 0; p < entries_.size(); ++p) {
    if (new_cell(p)) cells_.push_back({entries_[p].row, entries_[p].column, p, p});
    cells_.back().end = p + 1;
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
