#include "setup/initial_state.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "core/errors.hpp"
#include "core/format.hpp"
#include "core/random.hpp"
#include "io/disc_reader.hpp"
#include "kernel/cell_list.hpp"
#include "scene/scene_loader.hpp"
#include "setup/budget.hpp"
#include "setup/pile.hpp"
#include "setup/radii.hpp"

namespace chute {

namespace {

void set_material(Discs& d, std::size_t i, double radius, double mass, double inertia_factor) {
  d.radius[i] = radius;
  d.mass[i] = mass;
  d.inertia[i] = inertia_factor * mass * radius * radius;
}

// ---- the lattice ----------------------------------------------------------------------------

long lattice_columns(const Scene& s, double L) {
  const double R = s.particles.radius;
  const double columns = std::floor(L / (s.initial.spacing_R * R));
  if (columns < 1)
    throw SceneError("initial.spacing_R", 0,
                     "initial.spacing_R = " + brief(s.initial.spacing_R) + ": wider than the chute (L = " +
                         brief(L / R) + " R); valid: spacing_R <= L / R = " + brief(L / R));
  return static_cast<long>(columns);
}

// The mass and the moment of inertia are divided by every step: each must be a normal number,
// which R, M and f are on their own (the loader) but f M R^2 need not be.
void check_lattice_material(const Scene& s) {
  const double R = s.particles.radius, M = s.particles.mass;
  const double inertia = s.particles.inertia_factor * M * R * R;
  if (!s.particles.distribution.is_single() && std::isnormal(inertia)) {
    // The largest disc's: m = M (r/R)^2, so I = f M r^4 / R^2 (the smallest disc's is f M R^2).
    const double r = s.particles.distribution.largest(), m = disc_mass(s, r);
    const double largest = s.particles.inertia_factor * m * r * r;
    if (std::isnormal(m) && std::isnormal(largest)) return;
    throw SceneError("particles.radius", 0,
                     "particles.radius: the largest disc (r = " + brief(r) + " m) has mass M (r/R)^2 = " + brief(m) +
                         " kg and moment of inertia f m r^2 = " + brief(largest) +
                         " kg m^2 with particles.mass = " + brief(M) +
                         " kg; valid: both normal numbers (2.2e-308 .. 1.8e308), they divide every step");
  }
  if (std::isnormal(inertia)) return;
  throw SceneError("particles.radius", 0,
                   "particles.radius = " + brief(R) + " m with particles.mass = " + brief(M) +
                       " kg: the moment of inertia f M R^2 = " + brief(inertia) +
                       " kg m^2 is not a normal number (the torque is divided by it every step); valid: "
                       "2.2e-308 <= f M R^2 <= 1.8e308");
}

// Everything initial_discs checks of a lattice start before placing a disc (and `check`
// without placing any): the pile's depth, the columns, the material, the memory.
void check_lattice(const Scene& s, double L) {
  const std::string count_text = "particles.count = " + std::to_string(s.particles.count);
  check_pile_fits(s, L, static_cast<std::size_t>(s.particles.count), "particles.count", count_text);
  lattice_columns(s, L);
  check_lattice_material(s);
  check_discs_fit(s, static_cast<double>(s.particles.count), "particles.count", count_text);
}

// The lattice's sites in row-major order, disc i at site i; with a radius distribution disc i
// has the i-th drawn radius (setup/radii.hpp). The loader has checked that the pitch holds two
// of the largest discs with their disturbance, and that the lowest row clears the bed.
Discs lattice(const Scene& s, double L) {
  const double R = s.particles.radius;
  const double pitch = s.initial.spacing_R * R;
  const long columns = lattice_columns(s, L);
  const double column_pitch = L / static_cast<double>(columns);
  const double jitter = s.initial.disturbance_R * R;
  Random rng(s.seed, kStreamLattice);
  Discs d;
  d.resize(static_cast<std::size_t>(s.particles.count));
  if (!s.particles.distribution.is_single()) {
    const std::vector<double> radii = draw_radii(s.particles.distribution, d.size(), s.seed);
    for (std::size_t i = 0; i < d.size(); ++i)
      set_material(d, i, radii[i], disc_mass(s, radii[i]), s.particles.inertia_factor);
  }
  for (std::size_t i = 0; i < d.size(); ++i) {
    const long row = static_cast<long>(i) / columns, col = static_cast<long>(i) % columns;
    d.x[i] = (static_cast<double>(col) + 0.5) * column_pitch + rng.uniform(-jitter, jitter);
    d.y[i] = s.initial.first_row_height_R * R + static_cast<double>(row) * pitch +
             rng.uniform(-jitter, jitter);
    wrap_periodic(d.x[i], d.image[i], L);
    if (s.particles.distribution.is_single()) set_material(d, i, R, s.particles.mass, s.particles.inertia_factor);
  }
  return d;
}

// ---- reading a start file -------------------------------------------------------------------

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return out;
}

bool is_blank(const std::string& line) { return line.find_first_not_of(" \t\r") == std::string::npos; }

// Spreadsheets write one before the header; it is no part of the first column's name.
void strip_byte_order_mark(std::string& line) {
  constexpr std::string_view kBom = "\xEF\xBB\xBF";
  if (line.compare(0, kBom.size(), kBom) == 0) line.erase(0, kBom.size());
}

// No disc's row comes near this (the limit of a scene file too); a longer line is a damaged or
// foreign file, refused before it takes memory (std::getline would grow the string to the whole
// line, gigabytes for a file of one long line, and stop reading at the first line it cannot hold).
constexpr std::size_t kMaxCsvLineBytes = 1024 * 1024;

// Reads line `line_no` of the CSV start file `path` into `line`, without its '\n'; false at the
// end of the file. A line longer than kMaxCsvLineBytes is a SceneError naming the line.
bool read_csv_line(std::istream& in, std::string& line, const std::string& path, std::size_t line_no) {
  line.clear();
  std::streambuf& buffer = *in.rdbuf();
  for (int ch = buffer.sbumpc(); ch != std::char_traits<char>::eof(); ch = buffer.sbumpc()) {
    if (ch == '\n') return true;
    if (line.size() == kMaxCsvLineBytes)
      throw SceneError("initial.file", 0,
                       path + ":" + std::to_string(line_no) + ": the line is longer than " +
                           std::to_string(kMaxCsvLineBytes / (1024 * 1024)) +
                           " MiB, which no row of discs needs: not a CSV start file, or a damaged one");
    line.push_back(static_cast<char>(ch));
  }
  in.setstate(std::ios::eofbit);
  return !line.empty();
}

// Rows after the header (line 1), counted without keeping them, so the table is sized once (and
// a file too large for memory is refused before it is read).
std::size_t count_rows(std::istream& in, const std::string& path) {
  std::size_t rows = 0;
  std::string line;
  for (std::size_t line_no = 2; read_csv_line(in, line, path, line_no); ++line_no)
    if (!is_blank(line)) ++rows;
  return rows;
}

double parse_cell(const std::string& cell, const char* name, const std::string& where) {
  try {
    std::size_t used = 0;
    const double v = std::stod(cell, &used);
    if (used == cell.size()) return v;
  } catch (const std::out_of_range&) {
    throw SceneError("initial.file", 0,
                     where + ": column " + name + " = '" + excerpt(cell) +
                         "' is too large or too small for a double (nonzero magnitudes from 2.2e-308 to 1.8e308)");
  } catch (const std::invalid_argument&) {
  }
  throw SceneError("initial.file", 0, where + ": column " + name + " = '" + excerpt(cell) + "' is not a number");
}

DiscTable read_start_table(const Scene& s) {
  const std::string& path = s.initial.file;
  const bool is_csv = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
  if (is_csv) return read_discs_csv(path, s);
  require_regular_file(path, "initial.file");
  return read_discs_hdf5(path);
}

// ---- checking a start file's discs ----------------------------------------------------------

struct StartCheck {
  const Scene& scene;
  const Chute& chute;
  const std::string& path;

  [[noreturn]] void fail(std::size_t i, const std::string& problem) const {
    throw SceneError("initial.file", 0, path + ": disc " + std::to_string(i) + " " + problem);
  }

  void finite(std::size_t i, const char* name, double v) const {
    if (!std::isfinite(v)) fail(i, "has " + std::string(name) + " = " + brief(v) + "; valid: a finite number");
  }

  // r >= 1e-9 L: positions near x = L are rounded to about 1e-16 L, so such a disc's radius
  // still spans 10^7 roundings and its overlaps are resolved to a part in 10^4 of a percent of
  // r; the cell list also numbers its columns (L / 2 r_max) in 32 bits. r <= L/4: two discs
  // touch across at most one periodic image (r_i + r_j <= L/2), as chute.length_R >= 4 keeps
  // it for a lattice.
  void radius(std::size_t i, double r) const {
    const double L = chute.length, lo = kMinRadiusL * L, hi = kMaxRadiusL * L;
    if (!(r >= lo && r <= hi))
      fail(i, "has radius = " + brief(r) + " m; valid: 1e-9 L = " + brief(lo) + " m <= radius <= L/4 = " + brief(hi) +
                  " m (L = " + brief(L) + " m): a smaller disc is lost in the rounding of the positions, a larger "
                  "one touches a disc through two periodic images");
  }

  void material(std::size_t i, double r, double m) const {
    const double inertia = scene.particles.inertia_factor * m * r * r;
    if (!std::isnormal(m) || !(m > 0))
      fail(i, "has mass = " + brief(m) + " kg; valid: a normal positive number (2.2e-308 <= mass < 1.8e308 kg)");
    if (!std::isnormal(inertia))
      fail(i, "has the moment of inertia f m r^2 = " + brief(inertia) + " kg m^2 (mass " + brief(m) + " kg, radius " +
                  brief(r) + " m); valid: a normal positive number (the torque is divided by it every step)");
  }

  // |x| <= 1e6 L keeps the periodic image counter (a 32-bit integer) 2000 times below its
  // limit; |y| <= 1e6 L keeps the height as far from overflow and the cell list's row index.
  void position(std::size_t i, double x, double y) const {
    const double bound = kMaxStartCoordinateL * chute.length;
    for (const auto& [name, v] : {std::pair{"x", x}, std::pair{"y", y}})
      if (!(std::abs(v) <= bound))
        fail(i, "has " + std::string(name) + " = " + brief(v) + " m; valid: |" + std::string(name) +
                    "| <= 1e6 L = " + brief(bound) + " m (L = " + brief(chute.length) + " m)");
  }

  // The energy series and their balance guard add the discs' energies: each must be a number.
  void energy(std::size_t i, double m, double r, double vx, double vy, double omega) const {
    const double kinetic =
        0.5 * m * (vx * vx + vy * vy) + 0.5 * scene.particles.inertia_factor * m * r * r * omega * omega;
    if (!std::isfinite(kinetic))
      fail(i, "has a kinetic energy beyond a double (velocity (" + brief(vx) + ", " + brief(vy) + ") m/s, omega " +
                  brief(omega) + " rad/s, mass " + brief(m) + " kg); valid: 0.5 m v^2 + 0.5 I omega^2 < 1.8e308 J");
  }

  // The bed's discs sit on y = 0 and the flat wall is y = 0: a centre below is under the bed
  // (the below-bed guard's rule), and a disc that overlaps a bed disc or the wall deeper than
  // guards.max_overlap would trip the overlap guard at its first step.
  void clear_of_bed(std::size_t i, double x, double y, double r) const {
    const BedType type = scene.bed.type;
    if (type == BedType::none) return;
    const double limit = scene.guards.max_overlap;
    if (y < 0)
      fail(i, "at y = " + brief(y) + " m is below the bed's centre line; valid: y >= 0 with bed.type " + to_string(type));
    if (type == BedType::flat) {
      const double ratio = (r - y) / r;
      if (ratio > limit)
        fail(i, "at y = " + brief(y) + " m overlaps the flat bed by " + brief(ratio) +
                    " of its radius, beyond guards.max_overlap = " + brief(limit) + "; valid: y >= " +
                    brief(r * (1 - limit)) + " m");
      return;
    }
    const double reach = r + scene.bed.radius_ratio * scene.particles.radius;  // to any bed disc's centre
    if (y >= reach) return;
    const std::vector<double>& bx = chute.bed.x;  // sorted: the walk places them left to right
    const double L = chute.length, xw = x - L * std::floor(x / L);
    for (const double shift : {-L, 0.0, L}) {  // the disc's images: bed discs near x = 0 and x = L
      for (auto it = std::lower_bound(bx.begin(), bx.end(), xw + shift - reach);
           it != bx.end() && *it <= xw + shift + reach; ++it) {
        const std::size_t k = static_cast<std::size_t>(it - bx.begin());
        const double R_S = chute.bed.radius[k];
        const double dx = xw + shift - *it, dist = std::sqrt(dx * dx + y * y);
        const double ratio = (r + R_S - dist) / std::min(r, R_S);
        if (dist == 0) fail(i, "has the same centre as bed disc " + std::to_string(k));
        if (ratio > limit)
          fail(i, "at (" + brief(x) + ", " + brief(y) + ") m overlaps bed disc " + std::to_string(k) + " by " +
                      brief(ratio) + " of the smaller radius, beyond guards.max_overlap = " + brief(limit) +
                      "; the disc would start inside the bed");
      }
    }
  }

  void disc(const DiscTable& t, std::size_t i) const {
    for (const auto& [name, v] : {std::pair{"x", t.x[i]}, std::pair{"y", t.y[i]}, std::pair{"vx", t.vx[i]},
                                  std::pair{"vy", t.vy[i]}, std::pair{"omega", t.omega[i]},
                                  std::pair{"radius", t.radius[i]}, std::pair{"mass", t.mass[i]}})
      finite(i, name, v);
    radius(i, t.radius[i]);
    material(i, t.radius[i], t.mass[i]);
    position(i, t.x[i], t.y[i]);
    energy(i, t.mass[i], t.radius[i], t.vx[i], t.vy[i], t.omega[i]);
    clear_of_bed(i, t.x[i], t.y[i], t.radius[i]);
  }
};

void check_table_shape(const DiscTable& t, const std::string& path) {
  const std::size_t n = t.x.size();
  for (const auto* v : {&t.y, &t.vx, &t.vy, &t.omega, &t.radius, &t.mass})
    if (v->size() != n) throw SceneError("initial.file", 0, path + ": the columns differ in length");
  if (n == 0) throw SceneError("initial.file", 0, path + ": holds no discs");
}

// The table's columns become the discs' arrays (moved, not copied: a copy would hold a start
// state of 10^6 discs twice while it is read).
Discs from_table(DiscTable&& t, const Scene& s, double L) {
  const std::size_t n = t.x.size();
  Discs d;
  d.x = std::move(t.x), d.y = std::move(t.y);
  d.vx = std::move(t.vx), d.vy = std::move(t.vy), d.omega = std::move(t.omega);
  d.radius = std::move(t.radius), d.mass = std::move(t.mass);
  d.image.assign(n, 0);
  for (auto* v : {&d.inertia, &d.fx, &d.fy, &d.torque}) v->assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    wrap_periodic(d.x[i], d.image[i], L);
    set_material(d, i, d.radius[i], d.mass[i], s.particles.inertia_factor);
  }
  return d;
}

// Discs from a file that overlap beyond the overlap guard (or share a centre, where the contact
// has no direction and exerts no force) are rejected by name, before any work.
void check_file_discs_apart(const Discs& d, double L, double limit, const std::string& path) {
  double max_radius = 0;
  for (double r : d.radius) max_radius = std::max(max_radius, r);
  CellList cells;
  cells.build(d, BedDiscs{}, L, 2.0 * max_radius);
  cells.for_each_candidate_pair([&](std::uint32_t i, std::uint32_t j) {
    if (i > j) std::swap(i, j);
    const double dx = minimum_image(d.x[i] - d.x[j], L), dy = d.y[i] - d.y[j];
    const double dist = std::sqrt(dx * dx + dy * dy);
    const double ratio = (d.radius[i] + d.radius[j] - dist) / std::min(d.radius[i], d.radius[j]);
    if (dist == 0)
      throw SceneError("initial.file", 0,
                       path + ": discs " + std::to_string(i) + " and " + std::to_string(j) + " have the same centre");
    if (ratio > limit)
      throw SceneError("initial.file", 0,
                       path + ": discs " + std::to_string(i) + " and " + std::to_string(j) + " overlap by " +
                           brief(ratio) + " of the smaller radius, beyond guards.max_overlap = " + brief(limit) +
                           "; the discs cannot start like that");
  });
}

Discs file_discs(const Scene& s, const Chute& chute) {
  const std::string& path = s.initial.file;
  DiscTable t = read_start_table(s);
  check_table_shape(t, path);
  const std::size_t n = t.x.size();
  const std::string count_text = path + " (" + std::to_string(n) + " discs)";
  check_discs_fit(s, static_cast<double>(n), "initial.file", count_text);
  const StartCheck check{s, chute, path};
  for (std::size_t i = 0; i < n; ++i) check.disc(t, i);
  Discs d = from_table(std::move(t), s, chute.length);
  check_pile_fits(s, chute.length, d.size(), "initial.file", count_text);
  check_file_discs_apart(d, chute.length, s.guards.max_overlap, path);
  return d;
}

}  // namespace

DiscTable read_discs_csv(const std::string& path, const Scene& s) {
  require_regular_file(path, "initial.file");
  std::ifstream in(path);
  if (!in) throw IoError("cannot read initial.file '" + path + "'");
  std::string line;
  if (!read_csv_line(in, line, path, 1)) throw SceneError("initial.file", 0, path + ": empty CSV file");
  strip_byte_order_mark(line);
  const auto header = split_csv(line);
  std::map<std::string, std::size_t> column;
  for (std::size_t c = 0; c < header.size(); ++c) column[header[c]] = c;
  for (const char* required : {"x", "y"})
    if (!column.count(required))
      throw SceneError("initial.file", 0,
                       path + ": header must name columns x,y[,vx,vy,omega,radius,mass]; found '" + excerpt(line) +
                           "'");
  for (const auto& [name, c] : column)
    if (name != "x" && name != "y" && name != "vx" && name != "vy" && name != "omega" && name != "radius" &&
        name != "mass")
      throw SceneError("initial.file", 0,
                       path + ": unknown column '" + excerpt(name) + "'; valid: x,y,vx,vy,omega,radius,mass");
  const std::streampos body = in.tellg();
  const std::size_t rows = count_rows(in, path);
  check_discs_fit(s, static_cast<double>(rows), "initial.file", path + " (" + std::to_string(rows) + " rows)");
  in.clear();
  in.seekg(body);
  DiscTable t;
  for (auto* v : {&t.x, &t.y, &t.vx, &t.vy, &t.omega, &t.radius, &t.mass}) v->reserve(rows);
  for (std::size_t line_no = 2; read_csv_line(in, line, path, line_no); ++line_no) {
    if (is_blank(line)) continue;
    const auto cells = split_csv(line);
    const std::string where = path + ":" + std::to_string(line_no);
    if (cells.size() != header.size())
      throw SceneError("initial.file", 0,
                       where + ": expected " + std::to_string(header.size()) + " columns, found " +
                           std::to_string(cells.size()));
    auto value = [&](const char* name, double fallback) {
      const auto it = column.find(name);
      return it == column.end() ? fallback : parse_cell(cells[it->second], name, where);
    };
    t.x.push_back(value("x", 0));
    t.y.push_back(value("y", 0));
    t.vx.push_back(value("vx", 0));
    t.vy.push_back(value("vy", 0));
    t.omega.push_back(value("omega", 0));
    t.radius.push_back(value("radius", s.particles.radius));
    t.mass.push_back(value("mass", s.particles.mass));
  }
  return t;
}

Discs initial_discs(const Scene& s, const Chute& chute) {
  if (s.initial.kind == InitialKind::lattice) {
    check_lattice(s, chute.length);  // before placing them: 10^8 discs must fail at once
    return lattice(s, chute.length);
  }
  return file_discs(s, chute);
}

Discs initial_discs(const Scene& s, double chute_length) {
  Chute chute;
  if (s.initial.kind == InitialKind::file) chute = build_chute(s);
  chute.length = chute_length;
  return initial_discs(s, chute);
}

StartSummary start_summary(const Scene& s, double chute_length) {
  StartSummary summary;
  if (s.initial.kind == InitialKind::lattice) {
    check_lattice(s, chute_length);
    summary.discs = s.particles.count;
    summary.radius_min = summary.radius_max = s.particles.radius;
    summary.mass_min = summary.mass_max = s.particles.mass;
    if (!s.particles.distribution.is_single()) {  // drawn, not placed: the radii are the run's
      const std::vector<double> radii =
          draw_radii(s.particles.distribution, static_cast<std::size_t>(s.particles.count), s.seed);
      summary.sample = summarise_radii(radii, s.particles.distribution);
      summary.drawn = true;
      summary.radius_min = summary.sample.min, summary.radius_max = summary.sample.max;
      summary.mass_min = disc_mass(s, summary.sample.min), summary.mass_max = disc_mass(s, summary.sample.max);
    }
    return summary;
  }
  const Discs d = initial_discs(s, chute_length);
  const auto [r_min, r_max] = std::minmax_element(d.radius.begin(), d.radius.end());
  const auto [m_min, m_max] = std::minmax_element(d.mass.begin(), d.mass.end());
  summary.discs = static_cast<long>(d.size());
  summary.radius_min = *r_min, summary.radius_max = *r_max, summary.mass_min = *m_min, summary.mass_max = *m_max;
  return summary;
}

}  // namespace chute
