#pragma once
// Cell-list neighbour search, periodic along x, unbounded along y.
// Memory is O(number of discs) whatever the spread of heights: only occupied cells are stored
// (sorted by (row, column)), so a disc launched 1e6 R high costs one more cell, not a grid.

#include <algorithm>
#include <cstdint>
#include <vector>

#include "core/discs.hpp"

namespace chute {

class CellList {
 public:
  // Entity e < n_flow is flow disc e; e >= n_flow is bed disc e - n_flow. `cell_size` must be
  // at least the largest contact distance r_i + r_j; the chute length at least 2 cell sizes.
  // `threads`: how many share the build. The order is a total one (row, column, entity), so
  // every count builds the same list.
  void build(const Discs& flow, const BedDiscs& bed, double length, double cell_size, int threads = 1);

  // Calls visit(a, b) once for every unordered pair of entities in the same or adjacent cells
  // (candidates: the caller tests the distance), except pairs of two bed discs.
  template <class Visit>
  void for_each_candidate_pair(Visit&& visit) const {
    for_each_candidate_pair_from(0, cells_.size(), visit);
  }
  // The same for the pairs visited from cells [first_cell, last_cell) of the (row, column)
  // order, in the order for_each_candidate_pair visits them: consecutive ranges visit every
  // pair once, and their visits in turn are the whole visit (NeighbourList::build's threads).
  template <class Visit>
  void for_each_candidate_pair_from(std::size_t first_cell, std::size_t last_cell, Visit&& visit) const;
  // The first cell of each of `parts` ranges with about as many entries each, and the end.
  std::vector<std::size_t> cell_ranges(std::size_t parts) const;

  std::size_t occupied_cells() const { return cells_.size(); }
  std::int32_t columns() const { return columns_; }

 private:
  struct Entry {
    std::int64_t row;
    std::int32_t column;
    std::uint32_t entity;
    bool operator<(const Entry& o) const {  // a total order: each entity has one entry
      if (row != o.row) return row < o.row;
      if (column != o.column) return column < o.column;
      return entity < o.entity;
    }
  };
  struct Cell {
    std::int64_t row;
    std::int32_t column;
    std::uint32_t begin, end;  // range in entries_
  };
  const Cell* find(std::int64_t row, std::int32_t column) const;
  void sort_entries(int threads);
  void index_cells(int threads);
  std::int32_t wrap_column(std::int32_t c) const { return c < 0 ? c + columns_ : (c >= columns_ ? c - columns_ : c); }

  std::vector<Entry> entries_;
  std::vector<Cell> cells_;
  std::uint32_t n_flow_ = 0;
  std::int32_t columns_ = 1;
};

inline const CellList::Cell* CellList::find(std::int64_t row, std::int32_t column) const {
  const auto it = std::lower_bound(cells_.begin(), cells_.end(), std::pair{row, column},
                                   [](const Cell& c, const std::pair<std::int64_t, std::int32_t>& key) {
                                     return c.row < key.first || (c.row == key.first && c.column < key.second);
                                   });
  return (it != cells_.end() && it->row == row && it->column == column) ? &*it : nullptr;
}

template <class Visit>
void CellList::for_each_candidate_pair_from(std::size_t first_cell, std::size_t last_cell, Visit&& visit) const {
  auto cross = [&](const Cell& a, const Cell& b) {
    for (std::uint32_t p = a.begin; p < a.end; ++p)
      for (std::uint32_t q = b.begin; q < b.end; ++q) {
        const std::uint32_t ea = entries_[p].entity, eb = entries_[q].entity;
        if (ea < n_flow_ || eb < n_flow_) visit(ea, eb);
      }
  };
  auto before = [](const Cell& c, std::int64_t row, std::int32_t column) {
    return c.row < row || (c.row == row && c.column < column);
  };
  // The cells are visited in (row, column) order, so the neighbours in the row above are found
  // by a cursor that only moves forward; a binary search is left for the wrapped columns.
  std::size_t above = 0;  // first cell at or after (row + 1, column - 1)
  for (std::size_t k = first_cell; k < last_cell; ++k) {
    const Cell& c = cells_[k];
    for (std::uint32_t p = c.begin; p < c.end; ++p)
      for (std::uint32_t q = p + 1; q < c.end; ++q) {
        const std::uint32_t ea = entries_[p].entity, eb = entries_[q].entity;
        if (ea < n_flow_ || eb < n_flow_) visit(ea, eb);
      }
    // Half stencil: each pair of distinct neighbouring cells is visited from one side only.
    if (columns_ >= 3) {
      if (c.column + 1 < columns_) {
        if (k + 1 < cells_.size() && cells_[k + 1].row == c.row && cells_[k + 1].column == c.column + 1)
          cross(c, cells_[k + 1]);
      } else if (const Cell* n = find(c.row, 0)) {
        cross(c, *n);
      }
      while (above < cells_.size() && before(cells_[above], c.row + 1, c.column - 1)) ++above;
      if (c.column == 0)
        if (const Cell* n = find(c.row + 1, columns_ - 1)) cross(c, *n);
      for (std::size_t q = above; q < cells_.size() && cells_[q].row == c.row + 1 && cells_[q].column <= c.column + 1;
           ++q)
        cross(c, cells_[q]);
      if (c.column == columns_ - 1)
        if (const Cell* n = find(c.row + 1, 0)) cross(c, *n);
    } else if (const Cell* n = find(c.row + 1, 0)) {
      cross(c, *n);
    }
  }
}

}  // namespace chute
