// The cell list against an O(N^2) brute-force pair search (Cabana's neighbour-list test idea):
// the sorted sets of touching pairs must be identical.

#include <catch2/catch.hpp>
#include <random>
#include <set>
#include <utility>

#include "kernel/cell_list.hpp"
#include "kernel/neighbour_list.hpp"
#include <algorithm>
#include <cmath>
#include <cstring>
#include "support/test_support.hpp"

using namespace chute;

namespace {

using PairSet = std::set<std::pair<std::uint32_t, std::uint32_t>>;

struct Config {
  Discs flow;
  BedDiscs bed;
  double length;
  double cutoff;  // largest r_i + r_j
};

double radius_of(const Config& c, std::uint32_t e) {
  const std::size_t n = c.flow.size();
  return e < n ? c.flow.radius[e] : c.bed.radius[e - n];
}
double x_of(const Config& c, std::uint32_t e) {
  const std::size_t n = c.flow.size();
  return e < n ? c.flow.x[e] : c.bed.x[e - n];
}
double y_of(const Config& c, std::uint32_t e) {
  const std::size_t n = c.flow.size();
  return e < n ? c.flow.y[e] : c.bed.y[e - n];
}
bool touching(const Config& c, std::uint32_t a, std::uint32_t b) {
  const double dx = minimum_image(x_of(c, a) - x_of(c, b), c.length);
  const double dy = y_of(c, a) - y_of(c, b);
  const double reach = radius_of(c, a) + radius_of(c, b);
  return dx * dx + dy * dy < reach * reach;
}

PairSet brute_force(const Config& c) {
  PairSet out;
  const auto total = static_cast<std::uint32_t>(c.flow.size() + c.bed.size());
  const auto n = static_cast<std::uint32_t>(c.flow.size());
  for (std::uint32_t a = 0; a < total; ++a)
    for (std::uint32_t b = a + 1; b < total; ++b)
      if ((a < n || b < n) && touching(c, a, b)) out.insert({a, b});
  return out;
}

PairSet from_cell_list(const Config& c, std::size_t* visits = nullptr) {
  CellList cells;
  cells.build(c.flow, c.bed, c.length, c.cutoff);
  PairSet out;
  std::size_t count = 0;
  cells.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
    ++count;
    if (touching(c, a, b)) {
      const bool fresh = out.insert({std::min(a, b), std::max(a, b)}).second;
      REQUIRE(fresh);  // each pair is offered once
    }
  });
  if (visits) *visits = count;
  return out;
}

Config random_config(std::mt19937_64& rng, std::size_t n, double length, double height,
                     double r_min, double r_max, std::size_t n_bed) {
  std::uniform_real_distribution<double> ux(-0.5 * length, 1.5 * length), uy(-5.0, height),
      ur(r_min, r_max);
  Config c;
  c.flow = testing::discs_of(n, 1.0, 1.0);
  double r_largest = 0;
  for (std::size_t i = 0; i < n; ++i) {
    c.flow.radius[i] = ur(rng);
    r_largest = std::max(r_largest, c.flow.radius[i]);
    c.flow.x[i] = ux(rng);  // includes positions outside [0, L), as a Gear predictor can give
    c.flow.y[i] = uy(rng);
  }
  for (std::size_t k = 0; k < n_bed; ++k) {
    c.bed.x.push_back(length * static_cast<double>(k) / static_cast<double>(n_bed));
    c.bed.y.push_back(0.0);
    c.bed.radius.push_back(0.66);
    r_largest = std::max(r_largest, 0.66);
  }
  c.length = length;
  c.cutoff = 2 * r_largest;
  return c;
}

}  // namespace

TEST_CASE("cell list finds exactly the brute-force contacts", "[cell_list]") {
  std::mt19937_64 rng(12345);
  struct Case { std::size_t n; double length, height, rmin, rmax; std::size_t bed; };
  const Case cases[] = {
      {300, 50.0, 30.0, 1.0, 1.0, 38},   // the paper's geometry, dense
      {500, 40.0, 200.0, 0.3, 1.5, 0},   // polydisperse, ratio 5, free box
      {50, 4.5, 20.0, 1.0, 1.0, 3},      // chute too short for 3 columns: single-column path
      {200, 6.5, 40.0, 1.0, 1.0, 4},     // exactly 3 columns (smallest stencil without aliasing)
      {2, 8.0, 3.0, 1.0, 1.0, 0},        // tiny N
  };
  for (const Case& k : cases) {
    for (int repeat = 0; repeat < 5; ++repeat) {
      const Config c = random_config(rng, k.n, k.length, k.height, k.rmin, k.rmax, k.bed);
      const PairSet expected = brute_force(c);
      const PairSet found = from_cell_list(c);
      INFO("n = " << k.n << ", L = " << k.length << ", repeat " << repeat);
      CHECK(found == expected);
    }
  }
}

TEST_CASE("cell list memory does not grow with the height a disc reaches", "[cell_list]") {
  std::mt19937_64 rng(7);
  Config c = random_config(rng, 100, 50.0, 20.0, 1.0, 1.0, 38);
  c.flow.y[0] = 1e6;   // launched 1e6 R high
  c.flow.y[1] = -1e9;  // and one far below
  c.flow.y[2] = 1e300; // beyond any representable row index
  CellList cells;
  cells.build(c.flow, c.bed, c.length, c.cutoff);
  CHECK(cells.occupied_cells() <= c.flow.size() + c.bed.size());
  CHECK(from_cell_list(c) == brute_force(c));
}

TEST_CASE("cell list offers far fewer candidates than all pairs in a wide chute", "[cell_list]") {
  std::mt19937_64 rng(99);
  const Config c = random_config(rng, 2000, 1000.0, 20.0, 1.0, 1.0, 0);
  std::size_t visits = 0;
  from_cell_list(c, &visits);
  const double all_pairs = 2000.0 * 1999.0 / 2;
  CHECK(static_cast<double>(visits) < 0.02 * all_pairs);
}

TEST_CASE("neighbour list: every pair within reach plus skin, once, in the order the force loop needs", "[cell_list]") {
  std::mt19937_64 rng(2024);
  for (std::uint32_t max_lag : {NeighbourList::kNoLag, 40u}) {
    const Config c = random_config(rng, 400, 50.0, 40.0, 0.5, 1.0, 38);
    const double skin = 0.2;
    NeighbourList list(c.cutoff, skin, 1.0, max_lag);
    list.rebuild(c.flow, c.bed, c.length);
    // Brute force: every flow-flow and flow-bed pair closer than r_i + r_j + skin.
    const auto n = static_cast<std::uint32_t>(c.flow.size());
    PairSet expected_flow, expected_bed;
    for (std::uint32_t a = 0; a < n; ++a)
      for (std::uint32_t b = a + 1; b < n + c.bed.size(); ++b) {
        const double dx = minimum_image(x_of(c, a) - x_of(c, b), c.length), dy = y_of(c, a) - y_of(c, b);
        const double within = radius_of(c, a) + radius_of(c, b) + skin;
        if (dx * dx + dy * dy < within * within) (b < n ? expected_flow : expected_bed).insert({a, b < n ? b : b - n});
      }
    PairSet flow, bed;
    auto sorted_by_i = [](const std::vector<CandidatePair>& pairs) {
      return std::is_sorted(pairs.begin(), pairs.end(),
                            [](const CandidatePair& p, const CandidatePair& q) { return p.i < q.i; });
    };
    for (const CandidatePair& p : list.pairs()) {
      CHECK(p.i < p.j);
      CHECK(p.j - p.i <= list.lag());
      CHECK(p.j - p.i <= max_lag);
      CHECK(flow.insert({p.i, p.j}).second);
    }
    for (const CandidatePair& p : list.far_pairs()) {
      CHECK(p.j - p.i > max_lag);
      CHECK(flow.insert({p.i, p.j}).second);
    }
    for (const CandidatePair& p : list.bed_pairs()) CHECK(bed.insert({p.i, p.j}).second);
    INFO("max_lag " << max_lag);
    CHECK(sorted_by_i(list.pairs()));
    CHECK(sorted_by_i(list.far_pairs()));
    CHECK(sorted_by_i(list.bed_pairs()));
    CHECK(flow == expected_flow);
    CHECK(bed == expected_bed);
    if (max_lag != NeighbourList::kNoLag) CHECK(!list.far_pairs().empty());  // random discs: lags of every size
  }
}

TEST_CASE("wrap_once gives wrap_periodic's bits for every x within one length of the chute", "[cell_list]") {
  const double length = 501.6;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.999 * length, 1.999 * length);
  std::vector<double> xs = {0.0, -0.0, length, std::nextafter(length, 0.0), std::nextafter(0.0, -1.0), -1e-300,
                            -1e-14, -5e-14, 2 * length * 0.999, -0.999 * length};
  for (int k = 0; k < 200000; ++k) xs.push_back(u(rng));
  for (int k = 1; k < 2000; ++k) xs.push_back(-std::ldexp(1.0, -k % 60) * 1e-12 * k);  // hairs below 0
  std::size_t differ = 0;
  for (double x : xs) {
    double a = x, b = x;
    std::int32_t ia = 3, ib = 3;
    wrap_periodic(a, ia, length);
    const bool inside = wrap_once(b, ib, length);
    if (!inside || std::memcmp(&a, &b, sizeof a) != 0 || ia != ib) ++differ;
  }
  CHECK(differ == 0);
  for (double far : {3.5 * length, -1.5 * length}) {  // further out: wrap_once says so
    std::int32_t image = 0;
    CHECK_FALSE(wrap_once(far, image, length));
  }
}

TEST_CASE("neighbour list: threads build the same lists, pair for pair, as one", "[cell_list][threads]") {
  // Enough discs for the threaded build (kThreadedFromDiscs), cut into ranges of cells at every count.
  std::mt19937_64 rng(7);
  const Config c = random_config(rng, 3 * kThreadedFromDiscs, 3000.0, 20.0, 0.5, 1.0, 1500);
  auto lists = [&](int threads) {
    NeighbourList list(c.cutoff, 0.2, 1.0, 20000);  // random indices: most pairs near, some far
    list.set_threads(threads);  // 30 000 discs: beyond kThreadedFromDiscs
    list.rebuild(c.flow, c.bed, c.length);
    return list;
  };
  auto same = [](const std::vector<CandidatePair>& a, const std::vector<CandidatePair>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(CandidatePair)) == 0;
  };
  const NeighbourList one = lists(1);
  REQUIRE(one.pairs().size() > c.flow.size());
  REQUIRE(!one.far_pairs().empty());
  REQUIRE(!one.bed_pairs().empty());
  for (int threads : {2, 3, 8}) {
    const NeighbourList many = lists(threads);
    INFO(threads << " threads");
    CHECK(same(many.pairs(), one.pairs()));
    CHECK(same(many.far_pairs(), one.far_pairs()));
    CHECK(same(many.bed_pairs(), one.bed_pairs()));
    CHECK(many.lag() == one.lag());
  }
}

TEST_CASE("cell list: threads build the same cells, visiting the same candidates in the same order", "[cell_list][threads]") {
  std::mt19937_64 rng(11);
  for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{5}, std::size_t{20011}}) {
    Config c = random_config(rng, n, 400.0, 60.0, 0.5, 1.0, n == 0 ? 0 : 300);
    if (n > 4) {  // a disc launched far up, one below the bed, one not finite: rows of their own
      c.flow.y[1] = 1e9;
      c.flow.y[2] = -1e12;
      c.flow.y[3] = std::nan("");
    }
    auto visits = [&](int threads) {
      CellList cells;
      cells.build(c.flow, c.bed, c.length, c.cutoff, threads);
      std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
      cells.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) { out.emplace_back(a, b); });
      return std::pair{cells.occupied_cells(), out};
    };
    const auto one = visits(1);
    if (n == 20011) REQUIRE(one.second.size() > n);  // a dense packing: more candidates than discs
    for (int threads : {2, 3, 8}) {
      INFO(n << " discs, " << threads << " threads");
      const auto many = visits(threads);
      CHECK(many.first == one.first);
      CHECK(many.second == one.second);
    }
  }
}
