// particles.radius as a distribution: the scene keys and their errors, the draws against the
// distributions' moments, and the lattice start they give (no overlap, masses by area). The
// moments here are computed by quadrature of each density, independently of the closed forms
// in core/radius_maths.hpp (which are checked against them).

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

#include "core/errors.hpp"
#include "core/radius_maths.hpp"
#include "scene/scene_loader.hpp"
#include "setup/bed.hpp"
#include "setup/derived.hpp"
#include "setup/initial_state.hpp"
#include "setup/radii.hpp"

using namespace chute;
using Catch::Matchers::Contains;

namespace {

// A scene of `count` discs with the radius given as YAML on line 6 and the lattice's keys.
std::string scene_text(const std::string& radius, const std::string& initial, long count = 400,
                       const std::string& bed = "smooth", double length_R = 200) {
  return "chute:\n"
         "  angle_deg: 20\n"
         "  length_R: " + std::to_string(length_R) + "\n"
         "particles:\n"
         "  count: " + std::to_string(count) + "\n"
         "  radius: " + radius + "\n"
         "bed:\n"
         "  type: " + bed + "\n"
         "initial:\n" + initial +
         "integration:\n"
         "  dt: 0.001\n"
         "  steps: 10\n";
}

LoadedScene load(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return load_scene_text(text, "scene.yaml", overrides);
}

SceneError error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    load(text, overrides);
  } catch (const SceneError& e) {
    return e;
  }
  throw std::runtime_error("expected a SceneError, the scene loaded");
}

const std::string kUniform = "{distribution: uniform, min: 8, max: 12}";
const std::string kNormal = "{distribution: normal, mean: 10, std: 1.5, min: 7, max: 12}";
const std::string kLognormal = "{distribution: lognormal, median: 10, sigma: 0.25, min: 6, max: 20}";
const std::string kBidisperse = "{distribution: bidisperse, small: 10, large: 30, large_fraction: 0.25}";
// Room on the lattice for every distribution above (r_max / R up to 20/6 = 3.33).
const std::string kRoomy = "  spacing_R: 7\n  first_row_height_R: 4.2\n";
const std::string kBidisperseVolume =
    "{distribution: bidisperse, small: 10, large: 30, large_fraction: 0.5, fraction_of: volume}";

// ---- moments by quadrature -------------------------------------------------------------------

// Moments of a density on [a, b] (unnormalised), by composite Simpson with 20000 intervals:
// relative errors far below the sampling errors tested against.
struct Moments {
  double mean, variance, fourth;  // fourth: the fourth central moment, for the variance's error
};
Moments moments_of(const std::function<double(double)>& density, double a, double b) {
  const int n = 20000;
  const double h = (b - a) / n;
  auto integrate = [&](const std::function<double(double)>& f) {
    double sum = f(a) + f(b);
    for (int k = 1; k < n; ++k) sum += (k % 2 ? 4.0 : 2.0) * f(a + k * h);
    return sum * h / 3.0;
  };
  const double mass = integrate(density);
  const double mean = integrate([&](double r) { return r * density(r); }) / mass;
  const double variance = integrate([&](double r) { return (r - mean) * (r - mean) * density(r); }) / mass;
  const double fourth = integrate([&](double r) { return std::pow(r - mean, 4) * density(r); }) / mass;
  return {mean, variance, fourth};
}

Moments analytic_moments(const RadiusDistribution& d) {
  switch (d.law) {
    case RadiusLaw::uniform:
      return moments_of([](double) { return 1.0; }, d.min, d.max);
    case RadiusLaw::normal:
      return moments_of([&](double r) { return std::exp(-0.5 * std::pow((r - d.mean) / d.std, 2)); }, d.min, d.max);
    case RadiusLaw::lognormal:
      return moments_of([&](double r) { return std::exp(-0.5 * std::pow(std::log(r / d.median) / d.sigma, 2)) / r; },
                        d.min, d.max);
    default:
      throw std::logic_error("not continuous");
  }
}

double sample_mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}
double sample_variance(const std::vector<double>& v) {
  const double m = sample_mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return s / static_cast<double>(v.size() - 1);
}

// ---- the brute-force start check --------------------------------------------------------------

// The deepest overlap of any pair of flowing discs (through the periodic seam as well) and of
// any flowing disc with any bed disc, O(N^2); negative: every pair apart by that much.
double deepest_overlap(const Discs& d, const Chute& chute) {
  const double L = chute.length;
  double deepest = -INFINITY;
  for (std::size_t i = 0; i < d.size(); ++i) {
    for (std::size_t j = i + 1; j < d.size(); ++j) {
      const double dx = minimum_image(d.x[i] - d.x[j], L), dy = d.y[i] - d.y[j];
      deepest = std::max(deepest, d.radius[i] + d.radius[j] - std::sqrt(dx * dx + dy * dy));
    }
    for (std::size_t k = 0; k < chute.bed.size(); ++k) {
      const double dx = minimum_image(d.x[i] - chute.bed.x[k], L), dy = d.y[i] - chute.bed.y[k];
      deepest = std::max(deepest, d.radius[i] + chute.bed.radius[k] - std::sqrt(dx * dx + dy * dy));
    }
  }
  return deepest;
}

}  // namespace

TEST_CASE("radius distributions load with R their smallest radius and write back as given", "[polydisperse]") {
  const std::string lattice = kRoomy;
  for (const auto& [text, smallest, largest] :
       {std::tuple{kUniform, 8.0, 12.0}, std::tuple{kNormal, 7.0, 12.0}, std::tuple{kLognormal, 6.0, 20.0},
        std::tuple{kBidisperse, 10.0, 30.0}, std::tuple{kBidisperseVolume, 10.0, 30.0}}) {
    INFO(text);
    const LoadedScene first = load(scene_text(text, lattice));
    CHECK(first.scene.particles.radius == smallest);
    CHECK(first.scene.particles.distribution.largest() == largest);
    CHECK_FALSE(first.scene.particles.distribution.is_single());
    const LoadedScene again = load(first.resolved_yaml);  // what --resume reloads
    CHECK(again.resolved_yaml == first.resolved_yaml);
    CHECK(again.scene.particles.radius == smallest);
    CHECK(draw_radii(again.scene.particles.distribution, 100, 1) == draw_radii(first.scene.particles.distribution, 100, 1));
  }
  const LoadedScene bi = load(scene_text(kBidisperse, lattice));
  CHECK_THAT(bi.resolved_yaml,
             Contains("radius: {distribution: bidisperse, small: 10, large: 30, large_fraction: 0.25, fraction_of: number}"));
  CHECK(bi.scene.particles.distribution.fraction_basis == FractionBasis::number);
  // A number stays a number: R itself, written back as before.
  const LoadedScene single = load(scene_text("12.5", "  kind: lattice\n"));
  CHECK(single.scene.particles.distribution.is_single());
  CHECK(single.scene.particles.radius == 12.5);
  CHECK_THAT(single.resolved_yaml, Contains("  radius: 12.5\n"));
  // --set takes the whole mapping, and a number replaces a distribution.
  const LoadedScene set = load(scene_text("10", lattice), {"particles.radius={distribution: uniform, min: 9, max: 11}"});
  CHECK(set.scene.particles.distribution.law == RadiusLaw::uniform);
  CHECK(set.scene.particles.radius == 9.0);
  CHECK(load(scene_text(kUniform, lattice), {"particles.radius=7"}).scene.particles.distribution.is_single());
}

TEST_CASE("a bad radius sub-key is named with its line and valid range", "[polydisperse]") {
  const std::string lattice = "  spacing_R: 6.2\n  first_row_height_R: 4\n";
  // Block style, so that each sub-key has its own line (7, 8, 9, ...).
  auto block = [&](const std::string& body) { return scene_text("\n" + body, lattice); };
  struct Case {
    std::string body, key;
    int line;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"    distribution: uniform\n    min: 8\n    maks: 12\n", "particles.radius.maks", 9,
       "unknown key 'particles.radius.maks' for distribution uniform; valid keys of distribution uniform: "
       "distribution, min, max"},
      {"    distribution: uniform\n    min: 8\n    max: 12\n    mean: 10\n", "particles.radius.mean", 10,
       "unknown key 'particles.radius.mean' for distribution uniform"},
      {"    distribution: gaussian\n    min: 8\n    max: 12\n", "particles.radius.distribution", 7,
       "not a valid choice; valid: one of uniform, normal, lognormal, bidisperse"},
      {"    min: 8\n    max: 12\n", "particles.radius", 6, "missing key 'distribution'"},
      {"    distribution: uniform\n    min: 8\n", "particles.radius.max", 6,
       "missing key 'particles.radius.max', required by distribution uniform"},
      {"    distribution: uniform\n    min: -1\n    max: 12\n", "particles.radius.min", 8,
       "particles.radius.min = -1: out of range; valid: min > 0 (m)"},
      {"    distribution: uniform\n    min: 12\n    max: 8\n", "particles.radius.max", 9,
       "not larger than min = 12 (line 8); valid: max > min (m)"},
      {"    distribution: uniform\n    min: 8\n    max: abc\n", "particles.radius.max", 9, "not a number"},
      {"    distribution: normal\n    mean: 10\n    std: 0\n    min: 7\n    max: 12\n", "particles.radius.std", 9,
       "std = 0: out of range; valid: std > 0 (m)"},
      {"    distribution: normal\n    mean: 10\n    std: 0.1\n    min: 11\n    max: 12\n", "particles.radius", 6,
       "of the untruncated normal distribution; valid: bounds that hold at least 0.01 of it"},
      {"    distribution: lognormal\n    median: 10\n    sigma: 0.2\n    min: 6\n", "particles.radius.max", 6,
       "required by distribution lognormal"},
      {"    distribution: bidisperse\n    small: 10\n    large: 30\n    large_fraction: 1\n",
       "particles.radius.large_fraction", 10, "large_fraction = 1: out of range; valid: 0 < large_fraction < 1"},
      {"    distribution: bidisperse\n    small: 10\n    large: 5\n    large_fraction: 0.5\n", "particles.radius.large",
       9, "not larger than small = 10 (line 8); valid: large > small (m)"},
      {"    distribution: bidisperse\n    small: 10\n    large: 30\n    large_fraction: 0.5\n    fraction_of: mass\n",
       "particles.radius.fraction_of", 11, "not a valid choice; valid: one of number, volume"},
      {"    distribution: uniform\n    min: 8\n    min: 9\n    max: 12\n", "particles.radius.min", 9,
       "duplicate key 'particles.radius.min' (first given at line 8)"},
  };
  for (const Case& c : cases) {
    INFO(c.body);
    const SceneError e = error_of(block(c.body));
    CHECK(e.key() == c.key);
    CHECK(e.line() == c.line);
    CHECK_THAT(e.what(), Contains("scene.yaml:" + std::to_string(c.line)));
    CHECK_THAT(e.what(), Contains(c.says));
  }
  // A sequence is neither a number nor a mapping.
  const SceneError seq = error_of(scene_text("[8, 12]", lattice));
  CHECK(seq.key() == "particles.radius");
  CHECK_THAT(seq.what(), Contains("expected a number or a distribution mapping, got a sequence"));
}

TEST_CASE("a radius distribution must fit the lattice - the chute and the start", "[polydisperse]") {
  SECTION("the pitch must hold two of the largest discs") {
    const SceneError e = error_of(scene_text(kBidisperse, "  spacing_R: 5.5\n  first_row_height_R: 4\n"));
    CHECK(e.key() == "initial.spacing_R");
    CHECK(e.line() == 10);
    CHECK_THAT(e.what(), Contains("scene.yaml:10: initial.spacing_R = 5.5: too small for the largest disc: "
                                  "particles.radius (line 6) draws radii up to 30 m = 3 R (R = 10 m, its smallest "
                                  "radius); valid: spacing_R > 2 * 3 = 6 (units of R)"));
    const SceneError by_default = error_of(scene_text(kBidisperse, "  first_row_height_R: 4\n"));
    CHECK_THAT(by_default.what(), Contains("initial.spacing_R = 2.2 (default): too small for the largest disc"));
  }
  SECTION("and its disturbance") {
    const SceneError e = error_of(scene_text(kBidisperse, "  spacing_R: 6.2\n  disturbance_R: 0.15\n  first_row_height_R: 4\n"));
    CHECK(e.key() == "initial.disturbance_R");
    CHECK(e.line() == 11);
    CHECK_THAT(e.what(), Contains("(spacing_R - 2 * 3)/2 = 0.1"));
  }
  SECTION("the lowest row must clear the bed with its largest disc") {
    const SceneError e = error_of(scene_text(kBidisperse, "  spacing_R: 6.2\n  first_row_height_R: 3.5\n"));
    CHECK(e.key() == "initial.first_row_height_R");
    CHECK_THAT(e.what(), Contains("is not > r_max/R + radius_ratio = 3.66"));
  }
  SECTION("the chute must be 4 of the largest radii long") {
    const SceneError e = error_of(scene_text(kBidisperse, "  spacing_R: 6.2\n  first_row_height_R: 4\n", 10, "smooth", 11));
    CHECK(e.key() == "chute.length_R");
    CHECK(e.line() == 3);
    CHECK_THAT(e.what(), Contains("valid: length_R >= 4 * 3 = 12"));
  }
  SECTION("not with a start file, which gives each radius itself") {
    const SceneError e = error_of(scene_text(kUniform, "  kind: file\n  file: start.csv\n"));
    CHECK(e.key() == "particles.radius");
    CHECK(e.line() == 6);
    CHECK_THAT(e.what(), Contains("a radius distribution needs the lattice start"));
  }
}

TEST_CASE("drawn radii match their distribution's moments within 4 standard errors", "[polydisperse]") {
  const std::size_t n = 20000;
  for (const std::string& text : {kUniform, kNormal, kLognormal}) {
    INFO(text);
    const RadiusDistribution d = load(scene_text(text, kRoomy)).scene.particles.distribution;
    const std::vector<double> r = draw_radii(d, n, 7);
    REQUIRE(r.size() == n);
    CHECK(*std::min_element(r.begin(), r.end()) >= d.min);
    CHECK(*std::max_element(r.begin(), r.end()) <= d.max);
    const Moments m = analytic_moments(d);
    const double se_mean = std::sqrt(m.variance / static_cast<double>(n));
    const double se_variance = std::sqrt((m.fourth - m.variance * m.variance) / static_cast<double>(n));
    CHECK(std::abs(sample_mean(r) - m.mean) < 4 * se_mean);
    CHECK(std::abs(sample_variance(r) - m.variance) < 4 * se_variance);
    // The closed forms the pile estimate uses agree with the quadrature.
    CHECK(mean_square_radius(d, 0) == Approx(m.variance + m.mean * m.mean).epsilon(1e-9));
  }
  SECTION("bidisperse counts are exact, by number and by volume") {
    const RadiusDistribution by_number = load(scene_text(kBidisperse, "  spacing_R: 6.2\n  first_row_height_R: 4\n")).scene.particles.distribution;
    const RadiusDistribution by_volume =
        load(scene_text(kBidisperseVolume, "  spacing_R: 6.2\n  first_row_height_R: 4\n")).scene.particles.distribution;
    for (std::size_t count : {std::size_t{1}, std::size_t{7}, std::size_t{399}, n}) {
      INFO(count);
      const std::vector<double> a = draw_radii(by_number, count, 3);
      CHECK(std::count(a.begin(), a.end(), 30.0) == std::llround(0.25 * static_cast<double>(count)));
      CHECK(std::count(a.begin(), a.end(), 10.0) + std::count(a.begin(), a.end(), 30.0) == static_cast<long>(count));
      // Half the area in large discs of 9 times the area: n_L / n = (1/9) / (1/9 + 1) = 0.1.
      const std::vector<double> b = draw_radii(by_volume, count, 3);
      CHECK(std::count(b.begin(), b.end(), 30.0) == std::llround(0.1 * static_cast<double>(count)));
    }
    // The large discs are spread over the lattice, not put on the first sites: each half holds
    // about its share (hypergeometric spread sqrt(n/2 f (1 - f) / 2) = 31; 8 of them allowed,
    // against 2500 if they were not shuffled).
    const std::vector<double> a = draw_radii(by_number, n, 3);
    const auto first_half = std::count(a.begin(), a.begin() + n / 2, 30.0);
    CHECK(std::abs(static_cast<double>(first_half) - 0.25 * n / 2) < 8 * 31);
  }
}

TEST_CASE("the same seed draws the same radii and another seed others", "[polydisperse]") {
  for (const std::string& text : {kUniform, kNormal, kLognormal, kBidisperse}) {
    INFO(text);
    const RadiusDistribution d = load(scene_text(text, kRoomy)).scene.particles.distribution;
    const std::vector<double> a = draw_radii(d, 500, 1), b = draw_radii(d, 500, 1), c = draw_radii(d, 500, 2);
    CHECK(a == b);
    CHECK(a != c);
  }
}

TEST_CASE("a polydisperse lattice start has no overlapping pair and masses that scale with area", "[polydisperse]") {
  struct Case {
    std::string radius, initial, bed;
  };
  // Each disturbance just below its limit (spacing_R - 2 r_max/R)/2, the lowest row just clear of
  // the bed: the tightest starts the loader allows.
  const std::vector<Case> cases = {
      {kUniform, "  spacing_R: 3.2\n  disturbance_R: 0.0999\n  first_row_height_R: 2.3\n", "rough"},
      {kNormal, "  spacing_R: 3.6\n  disturbance_R: 0.0856\n  first_row_height_R: 2.5\n", "smooth"},
      {kLognormal, "  spacing_R: 7\n  disturbance_R: 0.1666\n  first_row_height_R: 4.2\n", "rough"},
      {kBidisperse, "  spacing_R: 6.2\n  disturbance_R: 0.0999\n  first_row_height_R: 3.8\n", "rough"},
      {kBidisperseVolume, "  spacing_R: 6.4\n  disturbance_R: 0.1999\n  first_row_height_R: 4\n", "flat"},
  };
  for (const Case& c : cases) {
    INFO(c.radius << " on " << c.bed);
    const Scene s = load(scene_text(c.radius, c.initial, 1500, c.bed, 120)).scene;
    const Chute chute = build_chute(s);
    const Discs d = initial_discs(s, chute);
    REQUIRE(d.size() == 1500);
    const RadiusDistribution& law = s.particles.distribution;
    const double R = s.particles.radius, M = s.particles.mass;
    bool sizes_ok = true, masses_ok = true;
    for (std::size_t i = 0; i < d.size(); ++i) {
      sizes_ok &= d.radius[i] >= law.smallest() && d.radius[i] <= law.largest();
      const double m = M * (d.radius[i] / R) * (d.radius[i] / R);
      masses_ok &= std::abs(d.mass[i] - m) <= 1e-15 * m &&
                   std::abs(d.inertia[i] - s.particles.inertia_factor * m * d.radius[i] * d.radius[i]) <=
                       1e-14 * d.inertia[i];
    }
    CHECK(sizes_ok);
    CHECK(masses_ok);
    CHECK(deepest_overlap(d, chute) < 0);
    if (s.bed.type == BedType::flat) {
      double lowest = INFINITY;
      for (std::size_t i = 0; i < d.size(); ++i) lowest = std::min(lowest, d.y[i] - d.radius[i]);
      CHECK(lowest > 0);
    }
    // The disturbance is drawn on its own stream: the positions are those of one size's lattice.
    Scene single = s;
    single.particles.distribution = RadiusDistribution{};
    const Discs plain = initial_discs(single, chute);
    CHECK(plain.x == d.x);
    CHECK(plain.y == d.y);
  }
}

TEST_CASE("check reports the drawn sample without placing a disc", "[polydisperse]") {
  const Scene s = load(scene_text(kBidisperse, "  spacing_R: 6.2\n  first_row_height_R: 4\n", 400)).scene;
  const DerivedQuantities q = derive_quantities(s);
  const std::string text = format_derived(q, s);
  CHECK(q.radius_min == 10.0);
  CHECK(q.radius_max == 30.0);
  CHECK(q.mass_max == 9.0);  // M (30/10)^2
  CHECK(q.radius_sample.large_count == 100);
  CHECK(q.radius_sample.small_count == 300);
  CHECK_THAT(text, Contains("reference radius R         10 m"));
  CHECK_THAT(text, Contains("species                    300 small (10 m), 100 large (30 m)"));
  CHECK_THAT(text, Contains("drawn radii                min 10 m, max 30 m, mean 15 m"));
  // The sample is the run's: the radii of the lattice start.
  const Discs d = initial_discs(s, build_chute(s));
  CHECK(summarise_radii(d.radius, s.particles.distribution).mean == q.radius_sample.mean);
  CHECK(summarise_radii(d.radius, s.particles.distribution).std == q.radius_sample.std);
}
