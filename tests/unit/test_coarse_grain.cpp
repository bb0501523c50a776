// The coarse-graining's identities, exact to round-off for every kernel and width: the kernel's
// integrals, the domain integrals of mass and contact stress, the kinetic stress of a shear flow
// without contacts, the two-body stress of one contact, the Heaviside area fraction against the
// exact disc-slab profile, and the smooth kernels' convergence to the Heaviside bins as w -> 0.

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "observe/coarse_grain.hpp"
#include "observe/profiles.hpp"
#include "support/test_support.hpp"

using namespace chute;
using chute::testing::discs_of;

namespace {

constexpr double kR = 1.0;

struct KernelCase {
  CgKernel kernel;
  double width;
};
const std::vector<KernelCase> kKernels = {
    {CgKernel::heaviside, 0.0}, {CgKernel::gaussian, 0.25 * kR}, {CgKernel::gaussian, 1.5 * kR},
    {CgKernel::lucy, 0.3 * kR}, {CgKernel::lucy, 2.0 * kR}};

// Bins wide enough that nothing of a kernel centred in [0, top] falls outside.
CgGrid grid_for(const KernelCase& k, double bin_width, double top, double length) {
  CgGrid g;
  g.kernel = k.kernel;
  g.width = k.width;
  g.bin_width = bin_width;
  const double reach = cg_support(k.kernel, k.width) + 2 * kR;
  const long below = static_cast<long>(std::ceil(reach / bin_width));
  g.origin = -static_cast<double>(below) * bin_width;
  g.bins = below + static_cast<long>(std::ceil((top + reach) / bin_width));
  g.length = length;
  g.diameter = 2 * kR;
  g.solid_density = 1.0 / (M_PI * kR * kR);
  return g;
}

// n discs of radius R at random heights in [R, top], random velocities.
Discs random_discs(std::size_t n, double length, double top, std::mt19937& rng) {
  Discs d = discs_of(n, kR, 1.0);
  std::uniform_real_distribution<double> x(0, length), y(kR, top), v(-2, 2), m(0.5, 2);
  for (std::size_t i = 0; i < n; ++i) {
    d.x[i] = x(rng), d.y[i] = y(rng), d.vx[i] = v(rng), d.vy[i] = v(rng);
    d.mass[i] = m(rng);
  }
  return d;
}

// Random contacts among the discs (any forces: the identities hold for every list), with bed
// contacts whose lines end at a contact point below the disc.
ContactList random_contacts(const Discs& d, std::size_t count, std::mt19937& rng) {
  std::uniform_int_distribution<std::size_t> pick(0, d.size() - 1);
  std::uniform_real_distribution<double> f(-5, 5), angle(0, 2 * M_PI), u(0, 1);
  ContactList out;
  for (std::size_t k = 0; k < count; ++k) {
    Contact c;
    c.i = static_cast<std::int32_t>(pick(rng));
    const bool bed = k % 5 == 0;
    c.kind = bed ? PartnerKind::bed : PartnerKind::disc;
    const double a = bed ? 0.5 * M_PI + (u(rng) - 0.5) : angle(rng);
    const double length = bed ? kR : 2 * kR * (0.9 + 0.1 * u(rng));
    c.nx = std::cos(a), c.ny = std::sin(a);
    c.branch_x = length * c.nx, c.branch_y = length * c.ny;
    if (k % 7 == 3) c.branch_y = 0, c.ny = 0, c.nx = 1, c.branch_x = 2 * kR;             // horizontal
    if (k % 11 == 4) c.branch_y = 1e-9 * kR, c.branch_x = 2 * kR;                        // nearly so
    c.partner = bed ? 0 : static_cast<std::int32_t>(pick(rng));
    c.fx = f(rng), c.fy = f(rng);
    out.push_back(c);
  }
  return out;
}

double relative(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

}  // namespace

TEST_CASE("coarse-graining kernels: C is the integral of phi and D of C, and each sums to one over the bins", "[cg]") {
  for (const KernelCase& k : kKernels) {
    if (k.kernel == CgKernel::heaviside) continue;
    INFO(static_cast<int>(k.kernel) << " w = " << k.width);
    const double s = cg_support(k.kernel, k.width);
    CHECK(cg_cumulative(k.kernel, k.width, -s * 1.001) == Approx(0).margin(1e-15));
    CHECK(cg_cumulative(k.kernel, k.width, s * 1.001) == Approx(1).epsilon(1e-15));
    CHECK(cg_cumulative(k.kernel, k.width, 0) == Approx(0.5).epsilon(1e-15));
    // D' = C, by central differences; D(x) = x beyond the support (zero mean), D(-x) = D(x) - x.
    for (double x : {-0.7 * s, -0.2 * s, 0.0, 0.1 * s, 0.6 * s}) {
      const double h = 1e-5 * k.width;
      const double slope = (cg_cumulative_integral(k.kernel, k.width, x + h) -
                            cg_cumulative_integral(k.kernel, k.width, x - h)) / (2 * h);
      CHECK(slope == Approx(cg_cumulative(k.kernel, k.width, x)).margin(1e-8));
      CHECK(cg_cumulative_integral(k.kernel, k.width, -x) ==
            Approx(cg_cumulative_integral(k.kernel, k.width, x) - x).margin(1e-12 * s));
    }
    CHECK(cg_cumulative_integral(k.kernel, k.width, 1.01 * s) == Approx(1.01 * s).epsilon(1e-12));
    // Continuous at the cut: D(s) = s from inside as from outside, C(s) = 1.
    CHECK(cg_cumulative_integral(k.kernel, k.width, s * (1 - 1e-12)) == Approx(s).epsilon(1e-9));
    CHECK(cg_cumulative(k.kernel, k.width, s * (1 - 1e-12)) == Approx(1).epsilon(1e-9));
    // The standard deviation, from the second moment int y^2 phi = 2 int (D(y) - max(y, 0)) dy: w
    // for Lucy; for the Gaussian cut at 3 w, that of a normal distribution truncated at 3 sigma,
    // w sqrt(1 - 6 pdf(3) / (1 - 2 cdf(-3))).
    double second = 0;
    const int n = 200000;
    for (int q = 0; q < n; ++q) {
      const double y = -s + (q + 0.5) * (2 * s / n);
      second += 2 * (cg_cumulative_integral(k.kernel, k.width, y) - std::max(y, 0.0)) * (2 * s / n);
    }
    const double pdf3 = std::exp(-4.5) / std::sqrt(2 * M_PI), kept = std::erf(3 / std::sqrt(2.0));
    const double expected = k.kernel == CgKernel::lucy ? k.width : k.width * std::sqrt(1 - 6 * pdf3 / kept);
    CHECK(std::sqrt(second) == Approx(expected).epsilon(1e-6));
  }
  for (const KernelCase& k : kKernels) {
    INFO(static_cast<int>(k.kernel) << " w = " << k.width);
    const CgGrid g = grid_for(k, 0.37 * kR, 10 * kR, 20 * kR);
    for (const auto& [ya, yb] : std::vector<std::pair<double, double>>{
             {3.3, 3.3}, {2.0, 4.5}, {4.5, 2.0}, {5.0, 5.0 + 1e-9}, {1.0, 1.0 + 3e-5}, {0.1, 0.7}}) {
      double point = 0, line = 0;
      for (long b = 0; b < g.bins; ++b) {
        const double y0 = g.origin + static_cast<double>(b) * g.bin_width, y1 = y0 + g.bin_width;
        point += cg_point_weight(k.kernel, k.width, y0, y1, ya) * g.bin_width;
        line += cg_line_weight(k.kernel, k.width, y0, y1, ya, yb) * g.bin_width;
      }
      CHECK(point == Approx(1).epsilon(1e-13));
      CHECK(line == Approx(1).epsilon(1e-11));
    }
  }
}

TEST_CASE("coarse-grained mass and contact stress integrate to the total mass and the virial", "[cg]") {
  std::mt19937 rng(5);
  const double length = 30 * kR, top = 25 * kR;
  const Discs d = random_discs(300, length, top, rng);
  const ContactList contacts = random_contacts(d, 900, rng);
  double mass = 0, virial[4] = {0, 0, 0, 0}, traction[2] = {0, 0};
  for (std::size_t i = 0; i < d.size(); ++i) mass += d.mass[i];
  for (const Contact& c : contacts) {
    virial[0] += c.fx * c.branch_x, virial[1] += c.fx * c.branch_y;
    virial[2] += c.fy * c.branch_x, virial[3] += c.fy * c.branch_y;
    if (c.kind != PartnerKind::disc) traction[0] += c.fx, traction[1] += c.fy;
  }
  for (const KernelCase& k : kKernels)
    for (double bin : {0.25 * kR, 1.0 * kR, 3.0 * kR}) {
      INFO(static_cast<int>(k.kernel) << " w = " << k.width << " D = " << bin);
      CoarseGrainer cg(grid_for(k, bin, top, length));
      cg.add(d, contacts, 0, 0.0);
      const CgSums& s = cg.sums();
      double m = 0, n = 0, v[4] = {0, 0, 0, 0}, t[2] = {0, 0};
      for (long b = 0; b < cg.grid().bins; ++b) {
        const auto q = static_cast<std::size_t>(b);
        m += s.mass[q] * bin * length, n += s.number[q] * bin * length;
        for (int a = 0; a < 4; ++a) v[a] += s.contact_stress[4 * q + a] * bin * length;
        for (int a = 0; a < 2; ++a) t[a] += s.bed_traction[2 * q + a] * bin * length;
      }
      CHECK(relative(m, mass) < 1e-12);
      CHECK(relative(n, 300.0) < 1e-12);
      for (int a = 0; a < 4; ++a) CHECK(relative(v[a], virial[a]) < 1e-11);
      for (int a = 0; a < 2; ++a) CHECK(relative(t[a], traction[a]) < 1e-11);
    }
}

TEST_CASE("coarse-grained kinetic stress of a shear flow without contacts is rho times the velocity covariance", "[cg]") {
  // Discs in a uniform shear u_x = gamma y with random fluctuations, Heaviside bins: per bin the
  // kinetic stress is the mass-weighted covariance of the velocities of the centres in it, / (L D).
  std::mt19937 rng(11);
  const double length = 40 * kR, top = 30 * kR, rate = 0.7, bin = 2 * kR;
  Discs d = random_discs(2000, length, top, rng);
  std::normal_distribution<double> noise(0, 0.3);
  for (std::size_t i = 0; i < d.size(); ++i) d.vx[i] = rate * d.y[i] + noise(rng), d.vy[i] = noise(rng);
  CgGrid g = grid_for({CgKernel::heaviside, 0}, bin, top, length);
  CoarseGrainer cg(g);
  cg.add(d, {}, 0, 0.0);
  const CgFields f = cg.fields();
  long checked = 0;
  for (long b = 0; b < g.bins; ++b) {
    const double y0 = g.origin + static_cast<double>(b) * bin, y1 = y0 + bin;
    double m = 0, px = 0, py = 0;
    for (std::size_t i = 0; i < d.size(); ++i)
      if (d.y[i] >= y0 && d.y[i] < y1) m += d.mass[i], px += d.mass[i] * d.vx[i], py += d.mass[i] * d.vy[i];
    if (m == 0) continue;
    const double ux = px / m, uy = py / m;
    double cov[4] = {0, 0, 0, 0};
    for (std::size_t i = 0; i < d.size(); ++i)
      if (d.y[i] >= y0 && d.y[i] < y1) {
        const double dx = d.vx[i] - ux, dy = d.vy[i] - uy;
        cov[0] += d.mass[i] * dx * dx, cov[1] += d.mass[i] * dx * dy, cov[2] += d.mass[i] * dy * dx,
            cov[3] += d.mass[i] * dy * dy;
      }
    const auto q = static_cast<std::size_t>(b);
    CHECK(f.mass_density[q] == Approx(m / (length * bin)).epsilon(1e-13));
    CHECK(f.velocity[2 * q] == Approx(ux).epsilon(1e-12));
    for (int a = 0; a < 4; ++a)
      CHECK(f.kinetic_stress[4 * q + a] == Approx(cov[a] / (length * bin)).epsilon(1e-9).margin(1e-12));
    CHECK(f.contact_stress[4 * q + 1] == 0);
    ++checked;
  }
  CHECK(checked > 12);
  // Away from the column's ends the shear rate is the imposed one, with the flow towards +x here
  // (downhill_sign -1: the downhill rate is -gamma).
  const std::size_t mid = static_cast<std::size_t>(g.bins / 2);
  CHECK(f.shear_rate[mid] == Approx(-rate).epsilon(0.25));
}

TEST_CASE("an empty bin has no kinetic stress, and the stress is kinetic plus contact in every bin", "[cg]") {
  // Discs in the lower third of the grid, contacts among them: the upper bins hold no material.
  std::mt19937 rng(23);
  const double length = 30 * kR, top = 30 * kR;
  Discs d = random_discs(200, length, top / 3, rng);
  std::normal_distribution<double> noise(0, 0.5);
  for (std::size_t i = 0; i < d.size(); ++i) d.vx[i] = noise(rng), d.vy[i] = noise(rng);
  const ContactList contacts = random_contacts(d, 400, rng);
  for (const KernelCase& k : kKernels) {
    CoarseGrainer cg(grid_for(k, 1.0 * kR, top, length));
    cg.add(d, contacts, 0, 0.0);
    const CgFields f = cg.fields();
    long empty = 0;
    for (long b = 0; b < cg.grid().bins; ++b) {
      const auto q = static_cast<std::size_t>(b);
      for (int a = 0; a < 4; ++a)
        CHECK(f.stress[4 * q + a] == f.kinetic_stress[4 * q + a] + f.contact_stress[4 * q + a]);
      if (f.mass_density[q] > 0) continue;
      ++empty;
      CHECK(std::isnan(f.velocity[2 * q]));
      for (int a = 0; a < 4; ++a) CHECK(f.kinetic_stress[4 * q + a] == 0.0);
    }
    CHECK(empty > 5);
  }
}

TEST_CASE("one contact between two discs in one bin gives the exact two-body stress", "[cg]") {
  const double length = 10 * kR, bin = 6 * kR;
  Discs d = discs_of(2, kR, 1.0);
  d.x = {4.0, 5.9}, d.y = {3.3, 3.9};  // both centres in the bin [0, 6R)
  Contact c;
  c.i = 1, c.partner = 0, c.kind = PartnerKind::disc;
  c.branch_x = d.x[1] - d.x[0], c.branch_y = d.y[1] - d.y[0];
  const double dist = std::hypot(c.branch_x, c.branch_y);
  c.nx = c.branch_x / dist, c.ny = c.branch_y / dist;
  c.fx = 3.0 * c.nx - 0.4 * c.ny, c.fy = 3.0 * c.ny + 0.4 * c.nx;  // a normal and a tangential part
  CgGrid g;
  g.kernel = CgKernel::heaviside, g.bin_width = bin, g.bins = 2, g.length = length, g.diameter = 2, g.solid_density = 1;
  CoarseGrainer cg(g);
  const ContactList contacts = {c};
  cg.add(d, contacts, 0, 0.0);
  const CgFields f = cg.fields();
  const double expected[4] = {c.fx * c.branch_x, c.fx * c.branch_y, c.fy * c.branch_x, c.fy * c.branch_y};
  for (int a = 0; a < 4; ++a) CHECK(f.contact_stress[a] == Approx(expected[a] / (length * bin)).epsilon(1e-14));
  for (int a = 0; a < 4; ++a) CHECK(f.contact_stress[4 + a] == 0);
  CHECK(f.coordination[0] == 1.0);
  CHECK(f.fabric[0] + f.fabric[3] == Approx(1.0).epsilon(1e-15));
  // Across a bin edge the line's share in each bin is its length fraction (exact for Heaviside).
  d.y = {2.0, 3.0};
  g.bin_width = 2.5 * kR, g.bins = 3;
  c.branch_y = 1.0, c.branch_x = d.x[1] - d.x[0];
  CoarseGrainer split(g);
  const ContactList split_contacts = {c};
  split.add(d, split_contacts, 0, 0.0);
  const CgFields s = split.fields();
  const double yy = c.fy * c.branch_y / length;
  CHECK(s.contact_stress[3] == Approx(0.5 * yy / g.bin_width).epsilon(1e-14));
  CHECK(s.contact_stress[4 + 3] == Approx(0.5 * yy / g.bin_width).epsilon(1e-14));
}

TEST_CASE("the Heaviside area fraction is the exact disc-slab profile", "[cg]") {
  std::mt19937 rng(3);
  const double length = 25 * kR, top = 20 * kR, bin = 0.7 * kR;
  Discs d = random_discs(150, length, top, rng);
  CgGrid g;
  g.kernel = CgKernel::heaviside, g.bin_width = bin, g.bins = 32, g.length = length;
  CoarseGrainer cg(g);
  cg.add(d, {}, 0, 0.0);
  ProfileAccumulator profile(bin, 32, length);
  profile.add(d, 0, 0.0, {});
  const CgFields f = cg.fields();
  const ProfileMeans p = profile.means();
  for (std::size_t k = 0; k < 32; ++k) CHECK(f.area_fraction[k] == Approx(p.area_fraction[k]).epsilon(1e-13).margin(1e-15));
}

TEST_CASE("smooth kernels converge to the Heaviside bins as the width shrinks", "[cg]") {
  std::mt19937 rng(8);
  const double length = 30 * kR, top = 20 * kR, bin = 2 * kR;
  const Discs d = random_discs(400, length, top, rng);
  const ContactList contacts = random_contacts(d, 800, rng);
  CgGrid h = grid_for({CgKernel::heaviside, 0}, bin, top, length);
  CoarseGrainer exact(h);
  exact.add(d, contacts, 0, 0.0);
  const CgFields limit = exact.fields();
  for (CgKernel kernel : {CgKernel::gaussian, CgKernel::lucy}) {
    // The contact stress converges smoothly; the mass density by steps, as fewer centres lie
    // within w of a bin edge.
    std::vector<double> stress_error, mass_error;
    for (double w : {0.4, 0.1, 0.025, 0.00625}) {
      CgGrid g = h;
      g.kernel = kernel, g.width = w * kR;  // the same bins
      CoarseGrainer cg(g);
      cg.add(d, contacts, 0, 0.0);
      const CgFields f = cg.fields();
      double es = 0, ss = 0, em = 0, sm = 0;
      for (std::size_t q = 0; q < static_cast<std::size_t>(g.bins); ++q) {
        es += std::abs(f.contact_stress[4 * q + 3] - limit.contact_stress[4 * q + 3]);
        ss += std::abs(limit.contact_stress[4 * q + 3]);
        em += std::abs(f.mass_density[q] - limit.mass_density[q]);
        sm += std::abs(limit.mass_density[q]);
      }
      stress_error.push_back(es / ss);
      mass_error.push_back(em / sm);
    }
    INFO("stress errors " << stress_error[0] << " " << stress_error[1] << " " << stress_error[2] << " "
                          << stress_error[3] << "; mass errors " << mass_error[0] << " " << mass_error[1] << " "
                          << mass_error[2] << " " << mass_error[3]);
    for (std::size_t k = 1; k < stress_error.size(); ++k) {
      CHECK(stress_error[k] < 0.5 * stress_error[k - 1]);
      CHECK(mass_error[k] <= mass_error[k - 1]);
    }
    CHECK(stress_error.back() < 1e-3);
    CHECK(mass_error.back() < 5e-3);
  }
}

TEST_CASE("steadiness per height compares consecutive windows", "[cg]") {
  CgFields a, b;
  a.velocity = {-1.0, 0, -2.0, 0, NAN, NAN};
  b.velocity = {-1.01, 0, -2.5, 0, NAN, NAN};
  a.area_fraction = {0.8, 0.7, 0};
  b.area_fraction = {0.8, 0.7, 0};
  const std::vector<int> steady = steady_bins(a, b, 0.02);  // tolerance 0.02 * 2.5 = 0.05 m/s
  CHECK(steady == std::vector<int>{1, 0, 1});
  b.area_fraction[0] = 0.75;
  CHECK(steady_bins(a, b, 0.02)[0] == 0);
  // A bin that filled since the previous window is not steady.
  b.velocity[4] = -1.0, b.area_fraction[2] = 0.6;
  CHECK(steady_bins(a, b, 0.02)[2] == 0);
}

TEST_CASE("every disc lands in a bin however the bin edges round - a flat wall's traction too", "[cg]") {
  // Heights just below an edge origin + k D where (y - origin) / D rounds up to k.
  for (double y : {1.7, 3.4, 3.9, 6.8, 7.3}) {
    Discs d = discs_of(1, 0.05, 2.0);
    d.y[0] = y;
    CgGrid g;
    g.kernel = CgKernel::heaviside, g.bin_width = 0.1, g.bins = 100, g.length = 1;
    CoarseGrainer cg(g);
    cg.add(d, {}, 0, 0.0);
    double mass = 0;
    for (double m : cg.sums().mass) mass += m * g.bin_width;
    CHECK(mass == Approx(2.0).epsilon(1e-15));
  }
  // A disc pressed into the flat wall: its contact point lies at -xi/2, below y = 0.
  Discs d = discs_of(1, 1.0, 1.0);
  d.y[0] = 0.99;
  Contact wall;
  wall.i = 0, wall.partner = -1, wall.kind = PartnerKind::wall;
  wall.nx = 0, wall.ny = 1, wall.overlap = 0.01, wall.fx = 0.3, wall.fy = 1.0;
  wall.branch_x = 0, wall.branch_y = 1.0 - 0.005;
  for (CgKernel kernel : {CgKernel::heaviside, CgKernel::lucy}) {
    Scene::CoarseGrain cg_scene;
    cg_scene.kernel = kernel, cg_scene.bin_width_R = 0.5, cg_scene.width_R = 0.5, cg_scene.height_R = 5;
    CoarseGrainer cg(cg_grid(cg_scene, 1.0, 20.0, 10.0, d));
    const ContactList contacts = {wall};
    cg.add(d, contacts, 0, 0.0);
    double traction[2] = {0, 0}, yy = 0;
    for (long b = 0; b < cg.grid().bins; ++b) {
      const auto q = static_cast<std::size_t>(b);
      traction[0] += cg.sums().bed_traction[2 * q] * 0.5 * 10, traction[1] += cg.sums().bed_traction[2 * q + 1] * 0.5 * 10;
      yy += cg.sums().contact_stress[4 * q + 3] * 0.5 * 10;
    }
    CHECK(traction[0] == Approx(0.3).epsilon(1e-13));
    CHECK(traction[1] == Approx(1.0).epsilon(1e-13));
    CHECK(yy == Approx(1.0 * 0.995).epsilon(1e-13));
  }
}

TEST_CASE("mu is tan(theta) with the sign of the slope: downhill follows gravity", "[cg]") {
  // One disc resting on the bed, its contact force balancing gravity exactly.
  for (double angle : {20.0, -20.0}) {
    const double t = angle * M_PI / 180, g = 9.81;
    Discs d = discs_of(1, 1.0, 1.0);
    d.y[0] = 3.0;
    Contact bed;
    bed.i = 0, bed.partner = 0, bed.kind = PartnerKind::bed;
    bed.fx = g * std::sin(t), bed.fy = g * std::cos(t);  // against gravity (-g sin, -g cos)
    bed.nx = 0, bed.ny = 1, bed.branch_x = 0, bed.branch_y = 1.0;
    Scene::CoarseGrain cg_scene;
    cg_scene.kernel = CgKernel::heaviside, cg_scene.bin_width_R = 10, cg_scene.height_R = 10;
    CoarseGrainer cg(cg_grid(cg_scene, 1.0, angle, 10.0, d));
    const ContactList contacts = {bed};
    cg.add(d, contacts, 0, 0.0);
    const CgFields f = cg.fields();
    const std::size_t bin = 1;  // [0, 10 R): the disc and its contact line
    CHECK(f.friction[bin] == Approx(std::tan(std::abs(t))).epsilon(1e-12));
  }
}

TEST_CASE("a smooth kernel carries each disc's area at its centre: phi = pi r^2 n", "[cg]") {
  std::mt19937 rng(2);
  const Discs d = random_discs(200, 20 * kR, 15 * kR, rng);
  CoarseGrainer cg(grid_for({CgKernel::lucy, 0.7 * kR}, 0.5 * kR, 15 * kR, 20 * kR));
  cg.add(d, {}, 0, 0.0);
  const CgFields f = cg.fields();
  for (std::size_t q = 0; q < f.area_fraction.size(); ++q)
    CHECK(f.area_fraction[q] == Approx(M_PI * kR * kR * f.number_density[q]).epsilon(1e-13).margin(1e-300));
}
