// The bed of fixed discs and the periodic fit of the chute length (paper §2, §3.1).

#include <catch2/catch.hpp>
#include <cmath>

#include "setup/bed.hpp"

using namespace chute;

namespace {
Scene bed_scene(BedType type, double length_R, double ratio, std::uint64_t seed) {
  Scene s;
  s.bed.type = type;
  s.chute.length_R = length_R;
  s.bed.radius_ratio = ratio;
  s.particles.radius = 10.0;
  s.seed = seed;
  return s;
}
}  // namespace

TEST_CASE("smooth bed: touching discs - L fitted into L0 to L0 + R_S", "[bed]") {
  for (double length_R : {4.0, 20.0, 37.3, 50.0, 51.1, 400.0})
    for (double ratio : {0.3, 0.66, 0.79}) {
      const Scene s = bed_scene(BedType::smooth, length_R, ratio, 1);
      const Chute c = build_chute(s);
      const double L0 = length_R * 10, R_S = ratio * 10;
      INFO("L0 " << L0 << " R_S " << R_S);
      REQUIRE(c.bed.size() >= 2);
      CHECK(c.bed.x[0] == 0.0);
      CHECK(c.length >= L0);
      CHECK(c.length < L0 + R_S);
      for (std::size_t k = 1; k < c.bed.size(); ++k)
        CHECK(c.bed.x[k] - c.bed.x[k - 1] == Approx(2 * R_S).epsilon(1e-12));
      const double closing = c.length - c.bed.x.back();
      CHECK(closing >= 2 * R_S * (1 - 1e-12));  // the first disc reappears without overlap
      CHECK(closing <= 3 * R_S * (1 + 1e-12));  // at most one slightly wider gap
      for (double r : c.bed.radius) CHECK(r == R_S);
    }
}

TEST_CASE("rough bed: every spacing - the closing one included - in 2 R_S to 2 sqrt(R R_S + R_S^2)", "[bed]") {
  for (std::uint64_t seed = 1; seed <= 300; ++seed)
    for (double length_R : {20.0, 50.0, 123.4}) {
      const Scene s = bed_scene(BedType::rough, length_R, 0.66, seed);
      const Chute c = build_chute(s);
      const double L0 = length_R * 10, R_S = 6.6, b = rough_bed_max_spacing(10.0, R_S);
      INFO("seed " << seed << " L0 " << L0);
      CHECK(c.bed.x[0] == 0.0);
      CHECK(c.length >= L0);
      CHECK(c.length < L0 + R_S);
      for (std::size_t k = 1; k <= c.bed.size(); ++k) {
        const double next = k < c.bed.size() ? c.bed.x[k] : c.length;
        const double spacing = next - c.bed.x[k - 1];
        CHECK(spacing >= 2 * R_S * (1 - 1e-12));
        CHECK(spacing <= b * (1 + 1e-12));
      }
    }
}

TEST_CASE("rough bed is random but reproducible from the seed", "[bed]") {
  const Chute a = build_chute(bed_scene(BedType::rough, 50, 0.66, 7));
  const Chute b = build_chute(bed_scene(BedType::rough, 50, 0.66, 7));
  const Chute c = build_chute(bed_scene(BedType::rough, 50, 0.66, 8));
  CHECK(a.bed.x == b.bed.x);
  CHECK(a.bed.x != c.bed.x);
}

TEST_CASE("the rough bed's largest spacing holds a resting disc on the tangent from the gap's midpoint", "[bed]") {
  // At spacing b the contact point of a disc resting in the gap is the foot of the
  // perpendicular from the gap's midpoint onto the contact normal: (b/2) cos(theta) = R_S.
  const double R = 1.0, R_S = 0.66, b = rough_bed_max_spacing(R, R_S);
  const double cos_theta = (b / 2) / (R + R_S);
  CHECK((b / 2) * cos_theta == Approx(R_S).epsilon(1e-12));
  // and the resting centre stands sqrt(R (R + R_S)) above the bed line, higher than R.
  const double height = std::sqrt((R + R_S) * (R + R_S) - b * b / 4);
  CHECK(height == Approx(std::sqrt(R * (R + R_S))).epsilon(1e-12));
}
