#include "observe/coarse_grain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "observe/profiles.hpp"

namespace chute {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A line shorter than this times w takes the midpoint rule instead of D differences.
constexpr double kShortLine = 1e-2;

// Lucy's kernel in u = |y| / c: phi = 5/(4c) (1 - 6u^2 + 8u^3 - 3u^4) on u < 1. Its integrals:
// P(u) = int_0^u (1 - 6s^2 + 8s^3 - 3s^4) ds and Q(u) = int_0^u P, so that C(y) = 1/2 + sign(y)
// (5/4) P(u) and, for y >= 0, D(y) = D(0) + y/2 + (5/4) c Q(u), D(0) = c/8 (D(c) = c: zero mean).
double lucy_range(double width) { return std::sqrt(10.5) * width; }
double lucy_p(double u) { return u * (1 + u * u * (-2 + u * (2 - 0.6 * u))); }
double lucy_q(double u) { return u * u * (0.5 + u * u * (-0.5 + u * (0.4 - 0.1 * u))); }

double standard_normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
double standard_normal_pdf(double z) { return std::exp(-0.5 * z * z) / std::sqrt(2.0 * M_PI); }

// The Gaussian cut at kGaussCut w and renormalised (MercuryCG's cutoff): its C is exactly 0 and 1
// at the cut, so the bins' weights still sum to one to round-off, and it reaches as far as Lucy's.
constexpr double kGaussCut = 3.0;
const double kGaussTail = standard_normal_cdf(-kGaussCut);  // the mass cut off on each side
const double kGaussKept = 1.0 - 2.0 * kGaussTail;
// w (z Phi(z) + phi(z)): the integral of Phi(s / w) ds, up to a constant.
double normal_cdf_integral(double width, double x) {
  const double z = x / width;
  return width * (z * standard_normal_cdf(z) + standard_normal_pdf(z));
}
// z Phi(z) + phi(z) at z = -kGaussCut: the integral of Phi below the cut, per w.
const double kGaussBelowCut = -kGaussCut * kGaussTail + standard_normal_pdf(kGaussCut);

// phi'(y), for the midpoint rule of a line much shorter than the kernel.
double kernel_slope(CgKernel k, double width, double y) {
  switch (k) {
    case CgKernel::heaviside: return 0.0;
    case CgKernel::gaussian:
      if (std::abs(y) >= kGaussCut * width) return 0.0;
      return -y / (width * width) * standard_normal_pdf(y / width) / width / kGaussKept;
    case CgKernel::lucy: {
      const double c = lucy_range(width), u = std::abs(y) / c;
      if (u >= 1) return 0.0;
      return -std::copysign(15.0 / (c * c) * u * (1 - u) * (1 - u), y);
    }
  }
  return 0.0;
}

}  // namespace

double cg_cumulative(CgKernel k, double width, double x) {
  switch (k) {
    case CgKernel::heaviside: return x > 0 ? 1.0 : 0.0;
    case CgKernel::gaussian:
      if (std::abs(x) >= kGaussCut * width) return x > 0 ? 1.0 : 0.0;
      return (standard_normal_cdf(x / width) - kGaussTail) / kGaussKept;
    case CgKernel::lucy: {
      const double c = lucy_range(width), u = std::abs(x) / c;
      if (u >= 1) return x > 0 ? 1.0 : 0.0;
      return 0.5 + std::copysign(1.25 * lucy_p(u), x);
    }
  }
  return 0.0;
}

double cg_cumulative_integral(CgKernel k, double width, double x) {
  switch (k) {
    case CgKernel::heaviside: return std::max(0.0, x);
    case CgKernel::gaussian: {
      const double cut = kGaussCut * width;
      if (x <= -cut) return 0.0;
      if (x >= cut) return x;
      return (normal_cdf_integral(width, x) - width * kGaussBelowCut - kGaussTail * (x + cut)) / kGaussKept;
    }
    case CgKernel::lucy: {
      const double c = lucy_range(width), a = std::abs(x), u = a / c;
      const double positive = u >= 1 ? a : 0.125 * c + 0.5 * a + 1.25 * c * lucy_q(u);
      return x >= 0 ? positive : positive - a;
    }
  }
  return 0.0;
}

double cg_support(CgKernel k, double width) {
  switch (k) {
    case CgKernel::heaviside: return 0.0;
    case CgKernel::gaussian: return kGaussCut * width;
    case CgKernel::lucy: return lucy_range(width);
  }
  return 0.0;
}

double cg_point_weight(CgKernel k, double width, double y0, double y1, double yc) {
  const double reach = cg_support(k, width);
  if (k != CgKernel::heaviside && (y0 >= yc + reach || y1 <= yc - reach)) return 0.0;
  return (cg_cumulative(k, width, y1 - yc) - cg_cumulative(k, width, y0 - yc)) / (y1 - y0);
}

double cg_line_weight(CgKernel k, double width, double y0, double y1, double ya, double yb) {
  const double delta = yb - ya, bin = y1 - y0;
  if (k == CgKernel::heaviside) {
    if (delta == 0) return cg_point_weight(k, width, y0, y1, ya);
    const double lo = std::min(ya, yb), hi = std::max(ya, yb);
    return std::max(0.0, std::min(hi, y1) - std::max(lo, y0)) / (hi - lo) / bin;
  }
  // Beyond the kernel's reach from the line: nothing (the D differences would only add rounding).
  const double reach = cg_support(k, width);
  if (y0 >= std::max(ya, yb) + reach || y1 <= std::min(ya, yb) - reach) return 0.0;
  // A line much shorter than the kernel: the D differences would cancel; the midpoint rule with
  // its delta^2 / 24 phi' term is exact to O(delta^4) there (1e-11 relative at delta = 1e-2 w,
  // where the D differences' rounding is as large).
  if (std::abs(delta) < kShortLine * width) {
    const double mid = 0.5 * (ya + yb);
    const double c = cg_cumulative(k, width, y1 - mid) - cg_cumulative(k, width, y0 - mid);
    const double curvature = kernel_slope(k, width, y1 - mid) - kernel_slope(k, width, y0 - mid);
    return (c + delta * delta / 24.0 * curvature) / bin;
  }
  auto d = [&](double x) { return cg_cumulative_integral(k, width, x); };
  return ((d(y1 - ya) - d(y1 - yb)) - (d(y0 - ya) - d(y0 - yb))) / (delta * bin);
}

CgGrid cg_grid(const Scene::CoarseGrain& cg, double radius_R, double angle_deg, double length, const Discs& discs) {
  CgGrid g;
  g.kernel = cg.kernel;
  g.width = cg.kernel == CgKernel::heaviside ? 0.0 : cg.width_R * radius_R;
  g.bin_width = cg.bin_width_R * radius_R;
  // Below 0 as far as the kernel reaches, and one bin more: a flat wall's contact points lie just
  // below y = 0 (at -xi/2).
  const long below = static_cast<long>(std::ceil(cg_support(g.kernel, g.width) / g.bin_width - 1e-9)) + 1;
  const long above = std::max(1L, static_cast<long>(std::ceil(cg.height_R / cg.bin_width_R - 1e-9)));
  g.origin = -static_cast<double>(below) * g.bin_width;
  g.bins = below + above;
  g.length = length;
  g.downhill_sign = angle_deg < 0 ? 1.0 : -1.0;  // gravity's x component is -g sin(angle) (docs/model.md)
  double radii = 0, mass = 0, area = 0;
  for (std::size_t i = 0; i < discs.size(); ++i)
    radii += discs.radius[i], mass += discs.mass[i], area += M_PI * discs.radius[i] * discs.radius[i];
  g.diameter = discs.size() > 0 ? 2.0 * radii / static_cast<double>(discs.size()) : 2.0 * radius_R;
  g.solid_density = area > 0 ? mass / area : 0.0;
  return g;
}

CoarseGrainer::CoarseGrainer(CgGrid grid) : grid_(grid) { reset(); }

void CoarseGrainer::reset() {
  const auto b = static_cast<std::size_t>(grid_.bins);
  sums_ = {};
  for (auto* v : {&sums_.number, &sums_.mass, &sums_.area, &sums_.contacts}) v->assign(b, 0.0);
  for (auto* v : {&sums_.momentum, &sums_.bed_traction}) v->assign(2 * b, 0.0);
  for (auto* v : {&sums_.momentum_flux, &sums_.contact_stress, &sums_.fabric}) v->assign(4 * b, 0.0);
}

std::vector<double> CoarseGrainer::bin_edges() const {
  std::vector<double> edges(static_cast<std::size_t>(grid_.bins) + 1);
  for (std::size_t k = 0; k < edges.size(); ++k) edges[k] = grid_.origin + static_cast<double>(k) * grid_.bin_width;
  return edges;
}

namespace {

// Bins that a quantity spread over heights [lo, hi] reaches with a kernel of half-width `reach`.
struct BinRange {
  long first, last;  // inclusive; first > last: none
};
BinRange bins_reached(const CgGrid& g, double lo, double hi, double reach) {
  // One bin more on each side: floor() of (y - origin) / D may round across an edge that
  // origin + k D does not, and the weights themselves are taken against origin + k D.
  const double from = (lo - reach - g.origin) / g.bin_width - 1, to = (hi + reach - g.origin) / g.bin_width + 1;
  if (!(to >= 0) || !(from < static_cast<double>(g.bins))) return {0, -1};
  return {std::max(0L, static_cast<long>(std::floor(from))), std::min(g.bins - 1, static_cast<long>(std::floor(to)))};
}

}  // namespace

void CoarseGrainer::add(const Discs& d, std::span<const Contact> contacts, long step, double time) {
  const CgGrid& g = grid_;
  const double inv_length = 1.0 / g.length, reach = cg_support(g.kernel, g.width);
  const bool smooth = g.kernel != CgKernel::heaviside;
  auto lower = [&](long k) { return g.origin + static_cast<double>(k) * g.bin_width; };
  if (sums_.samples == 0) sums_.first_time = time;
  sums_.last_step = step, sums_.last_time = time;
  ++sums_.samples;

  // Per disc: contacts and the fabric's n n summed (bed and wall contacts count for the disc).
  const std::size_t n = d.size();
  contacts_of_disc_.assign(4 * n, 0.0);  // (z, n_x n_x, n_x n_y, n_y n_y)
  auto note = [&](std::size_t i, double nx, double ny) {
    double* z = &contacts_of_disc_[4 * i];
    z[0] += 1, z[1] += nx * nx, z[2] += nx * ny, z[3] += ny * ny;
  };
  for (const Contact& c : contacts) {
    note(static_cast<std::size_t>(c.i), c.nx, c.ny);
    if (c.kind == PartnerKind::disc) note(static_cast<std::size_t>(c.partner), c.nx, c.ny);
  }

  for (std::size_t i = 0; i < n; ++i) {
    const double m = d.mass[i], vx = d.vx[i], vy = d.vy[i], yc = d.y[i];
    const double disc_area = M_PI * d.radius[i] * d.radius[i];
    const double* z = &contacts_of_disc_[4 * i];
    // C at each bin edge once: bin k gets (C(edge_k+1 - y) - C(edge_k - y)) / D.
    const BinRange centre = bins_reached(g, yc, yc, reach);
    double below = cg_cumulative(g.kernel, g.width, lower(centre.first) - yc);
    for (long k = centre.first; k <= centre.last; ++k) {
      const double above = cg_cumulative(g.kernel, g.width, lower(k + 1) - yc);
      const double w = (above - below) / g.bin_width * inv_length;
      below = above;
      const auto b = static_cast<std::size_t>(k);
      sums_.number[b] += w;
      sums_.mass[b] += m * w;
      sums_.momentum[2 * b] += m * vx * w;
      sums_.momentum[2 * b + 1] += m * vy * w;
      double* flux = &sums_.momentum_flux[4 * b];
      flux[0] += m * vx * vx * w, flux[1] += m * vx * vy * w, flux[2] += m * vy * vx * w, flux[3] += m * vy * vy * w;
      if (smooth) sums_.area[b] += disc_area * w;
      sums_.contacts[b] += z[0] * w;
      double* fabric = &sums_.fabric[4 * b];
      fabric[0] += z[1] * w, fabric[1] += z[2] * w, fabric[2] += z[2] * w, fabric[3] += z[3] * w;
    }
    if (g.kernel != CgKernel::heaviside) continue;  // the smooth kernels' area rides with the centre (above)
    const double r = d.radius[i];
    const BinRange body = bins_reached(g, yc - r, yc + r, 0.0);
    for (long k = body.first; k <= body.last; ++k)
      sums_.area[static_cast<std::size_t>(k)] += disc_slab_area(r, yc, lower(k), lower(k + 1)) / g.bin_width * inv_length;
  }

  for (const Contact& c : contacts) {
    const double yi = d.y[static_cast<std::size_t>(c.i)], ya = yi - c.branch_y;
    const BinRange line = bins_reached(g, std::min(ya, yi), std::max(ya, yi), reach);
    const double s00 = c.fx * c.branch_x * inv_length, s01 = c.fx * c.branch_y * inv_length;
    const double s10 = c.fy * c.branch_x * inv_length, s11 = c.fy * c.branch_y * inv_length;
    auto add_share = [&](long k, double w) {
      double* s = &sums_.contact_stress[4 * static_cast<std::size_t>(k)];
      s[0] += s00 * w, s[1] += s01 * w, s[2] += s10 * w, s[3] += s11 * w;
    };
    const double delta = yi - ya;
    if (smooth && std::abs(delta) >= kShortLine * g.width) {
      // The D differences at each edge once: bin k gets (G(edge_k+1) - G(edge_k)) / D with
      // G(e) = (D(e - ya) - D(e - yi)) / delta (cg_line_weight).
      auto edge_value = [&](long k) {
        const double e = lower(k);
        return (cg_cumulative_integral(g.kernel, g.width, e - ya) - cg_cumulative_integral(g.kernel, g.width, e - yi)) / delta;
      };
      double below = edge_value(line.first);
      for (long k = line.first; k <= line.last; ++k) {
        const double above = edge_value(k + 1);
        add_share(k, (above - below) / g.bin_width);
        below = above;
      }
    } else {
      for (long k = line.first; k <= line.last; ++k) add_share(k, cg_line_weight(g.kernel, g.width, lower(k), lower(k + 1), ya, yi));
    }
    if (c.kind == PartnerKind::disc) continue;
    // The boundary's force acts at the contact point (the line's lower end).
    const BinRange point = bins_reached(g, ya, ya, reach);
    for (long k = point.first; k <= point.last; ++k) {
      const double w = cg_point_weight(g.kernel, g.width, lower(k), lower(k + 1), ya) * inv_length;
      sums_.bed_traction[2 * static_cast<std::size_t>(k)] += c.fx * w;
      sums_.bed_traction[2 * static_cast<std::size_t>(k) + 1] += c.fy * w;
    }
  }
}

CgFields CoarseGrainer::fields() const {
  const CgGrid& g = grid_;
  const auto bins = static_cast<std::size_t>(g.bins);
  const double inv = sums_.samples > 0 ? 1.0 / static_cast<double>(sums_.samples) : kNaN;
  CgFields f;
  auto mean = [&](const std::vector<double>& sum) {
    std::vector<double> out(sum.size());
    for (std::size_t k = 0; k < sum.size(); ++k) out[k] = sum[k] * inv;
    return out;
  };
  f.number_density = mean(sums_.number);
  f.mass_density = mean(sums_.mass);
  f.area_fraction = mean(sums_.area);
  f.contact_stress = mean(sums_.contact_stress);
  f.bed_traction = mean(sums_.bed_traction);
  const std::vector<double> momentum = mean(sums_.momentum), flux = mean(sums_.momentum_flux);
  const std::vector<double> contacts = mean(sums_.contacts), fabric = mean(sums_.fabric);
  f.velocity.assign(2 * bins, kNaN);
  // An empty bin has no velocity (NaN) but no kinetic stress either (0), so that the stress is
  // the kinetic plus the contact part in every bin.
  f.kinetic_stress.assign(4 * bins, sums_.samples > 0 ? 0.0 : kNaN);
  f.stress.assign(4 * bins, kNaN);
  f.fabric.assign(4 * bins, kNaN);
  for (auto* v : {&f.pressure, &f.shear_stress, &f.friction, &f.temperature, &f.shear_rate, &f.inertial_number,
                  &f.coordination})
    v->assign(bins, kNaN);
  for (std::size_t k = 0; k < bins; ++k) {
    const double rho = f.mass_density[k];
    if (!(rho > 0)) {
      // No material: the contact stress may still pass through (a branch line crossing an empty
      // bin), so the total is the contact part alone.
      for (int a = 0; a < 4; ++a) f.stress[4 * k + a] = f.kinetic_stress[4 * k + a] + f.contact_stress[4 * k + a];
    } else {
      const double u[2] = {momentum[2 * k] / rho, momentum[2 * k + 1] / rho};
      f.velocity[2 * k] = u[0], f.velocity[2 * k + 1] = u[1];
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) {
          const std::size_t at = 4 * k + 2 * a + b;
          f.kinetic_stress[at] = flux[at] - rho * u[a] * u[b];
          f.stress[at] = f.kinetic_stress[at] + f.contact_stress[at];
        }
      f.temperature[k] = 0.5 * (f.kinetic_stress[4 * k] + f.kinetic_stress[4 * k + 3]) / rho;
    }
    const double number = f.number_density[k];
    if (number > 0) {
      f.coordination[k] = contacts[k] / number;
      for (int a = 0; a < 4; ++a) f.fabric[4 * k + a] = fabric[4 * k + a] / number;
    }
    const double* s = &f.stress[4 * k];
    f.pressure[k] = 0.5 * (s[0] + s[3]);
    f.shear_stress[k] = -g.downhill_sign * s[1];
    if (rho > 0 && s[3] > 0) f.friction[k] = f.shear_stress[k] / s[3];
  }
  // Shear rate between bin centres: central differences inside, one-sided at the ends and next
  // to a bin without material.
  auto ux = [&](std::size_t k) { return f.velocity[2 * k]; };
  for (std::size_t k = 0; k < bins; ++k) {
    if (std::isnan(ux(k))) continue;
    const bool below = k > 0 && !std::isnan(ux(k - 1)), above = k + 1 < bins && !std::isnan(ux(k + 1));
    double rate = kNaN;
    if (below && above)
      rate = (ux(k + 1) - ux(k - 1)) / (2 * g.bin_width);
    else if (above)
      rate = (ux(k + 1) - ux(k)) / g.bin_width;
    else if (below)
      rate = (ux(k) - ux(k - 1)) / g.bin_width;
    f.shear_rate[k] = g.downhill_sign * rate;
    const double p = f.pressure[k];
    if (p > 0 && g.solid_density > 0)
      f.inertial_number[k] = std::abs(f.shear_rate[k]) * g.diameter / std::sqrt(p / g.solid_density);
  }
  return f;
}

std::vector<int> steady_bins(const CgFields& previous, const CgFields& current, double tolerance) {
  const std::size_t bins = current.area_fraction.size();
  double largest_speed = 0;
  for (std::size_t k = 0; k < bins; ++k)
    for (const CgFields* f : {&previous, &current})
      if (std::isfinite(f->velocity[2 * k])) largest_speed = std::max(largest_speed, std::abs(f->velocity[2 * k]));
  std::vector<int> steady(bins, 1);
  for (std::size_t k = 0; k < bins; ++k) {
    const double u0 = previous.velocity[2 * k], u1 = current.velocity[2 * k];
    if (!std::isfinite(u0) && !std::isfinite(u1)) continue;  // empty in both
    if (!std::isfinite(u0) || !std::isfinite(u1)) {          // filled or emptied since
      steady[k] = 0;
      continue;
    }
    const bool speed_held = std::abs(u1 - u0) <= tolerance * largest_speed;
    const bool packing_held = std::abs(current.area_fraction[k] - previous.area_fraction[k]) <= tolerance;
    steady[k] = speed_held && packing_held ? 1 : 0;
  }
  return steady;
}

}  // namespace chute
