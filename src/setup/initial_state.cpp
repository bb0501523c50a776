#include "setup/initial_state.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "kernel/cell_list.hpp"
#include "setup/pile.hpp"
#include "core/errors.hpp"
#include "core/format.hpp"
#include "io/disc_reader.hpp"
#include "core/random.hpp"

namespace chute {

namespace {

void set_material(Discs& d, std::size_t i, double radius, double mass, double inertia_factor) {
  d.radius[i] = radius;
  d.mass[i] = mass;
  d.inertia[i] = inertia_factor * mass * radius * radius;
}

Discs lattice(const Scene& s, double L) {
  const double R = s.particles.radius;
  const double pitch = s.initial.spacing_R * R;
  const auto columns = static_cast<long>(std::floor(L / pitch));
  if (columns < 1)
    throw SceneError("initial.spacing_R", 0,
                     "initial.spacing_R = " + std::to_string(s.initial.spacing_R) +
                         ": wider than the chute (L = " + std::to_string(L / R) + " R)");
  const double column_pitch = L / static_cast<double>(columns);
  const double jitter = s.initial.disturbance_R * R;
  Random rng(s.seed, kStreamLattice);
  Discs d;
  d.resize(static_cast<std::size_t>(s.particles.count));
  for (std::size_t i = 0; i < d.size(); ++i) {
    const long row = static_cast<long>(i) / columns, col = static_cast<long>(i) % columns;
    d.x[i] = (static_cast<double>(col) + 0.5) * column_pitch + rng.uniform(-jitter, jitter);
    d.y[i] = s.initial.first_row_height_R * R + static_cast<double>(row) * pitch +
             rng.uniform(-jitter, jitter);
    wrap_periodic(d.x[i], d.image[i], L);
    set_material(d, i, R, s.particles.mass, s.particles.inertia_factor);
  }
  return d;
}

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

// The table's columns become the discs' arrays (moved, not copied: a copy would hold a start
// state of 10^6 discs twice while it is read).
Discs from_table(DiscTable&& t, const Scene& s, double L, const std::string& path) {
  const std::size_t n = t.x.size();
  Discs d;
  d.x = std::move(t.x), d.y = std::move(t.y);
  d.vx = std::move(t.vx), d.vy = std::move(t.vy), d.omega = std::move(t.omega);
  d.radius = std::move(t.radius), d.mass = std::move(t.mass);
  d.image.assign(n, 0);
  for (auto* v : {&d.inertia, &d.fx, &d.fy, &d.torque}) v->assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(d.radius[i] > 0) || !(d.mass[i] > 0) || !std::isfinite(d.x[i]) || !std::isfinite(d.y[i]))
      throw SceneError("initial.file", 0,
                       path + ": disc " + std::to_string(i) +
                           " needs finite position and radius > 0, mass > 0");
    wrap_periodic(d.x[i], d.image[i], L);
    set_material(d, i, d.radius[i], d.mass[i], s.particles.inertia_factor);
  }
  if (n == 0) throw SceneError("initial.file", 0, path + ": holds no discs");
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

}  // namespace

DiscTable read_discs_csv(const std::string& path, const Scene& s) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read initial.file '" + path + "'");
  std::string line;
  if (!std::getline(in, line)) throw SceneError("initial.file", 0, path + ": empty CSV file");
  const auto header = split_csv(line);
  std::map<std::string, std::size_t> column;
  for (std::size_t c = 0; c < header.size(); ++c) column[header[c]] = c;
  for (const char* required : {"x", "y"})
    if (!column.count(required))
      throw SceneError("initial.file", 0,
                       path + ": header must name columns x,y[,vx,vy,omega,radius,mass]; found '" +
                           line + "'");
  for (const auto& [name, c] : column)
    if (name != "x" && name != "y" && name != "vx" && name != "vy" && name != "omega" &&
        name != "radius" && name != "mass")
      throw SceneError("initial.file", 0, path + ": unknown column '" + name +
                                              "'; valid: x,y,vx,vy,omega,radius,mass");
  DiscTable t;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = split_csv(line);
    if (cells.size() != header.size())
      throw SceneError("initial.file", 0,
                       path + ":" + std::to_string(line_no) + ": expected " +
                           std::to_string(header.size()) + " columns, found " +
                           std::to_string(cells.size()));
    auto value = [&](const char* name, double fallback) {
      const auto it = column.find(name);
      if (it == column.end()) return fallback;
      try {
        std::size_t used = 0;
        const double v = std::stod(cells[it->second], &used);
        if (used != cells[it->second].size()) throw std::invalid_argument("trailing");
        return v;
      } catch (const std::exception&) {
        throw SceneError("initial.file", 0,
                         path + ":" + std::to_string(line_no) + ": column " + name + " = '" +
                             cells[it->second] + "' is not a number");
      }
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

Discs initial_discs(const Scene& s, double L) {
  if (s.initial.kind == InitialKind::lattice) {
    // Before placing them: a count near 10^8 must fail at once, not after allocating.
    check_pile_fits(s, L, static_cast<std::size_t>(s.particles.count), "particles.count",
                    "particles.count = " + std::to_string(s.particles.count));
    return lattice(s, L);
  }
  const std::string& path = s.initial.file;
  const bool is_csv = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
  Discs d = from_table(is_csv ? read_discs_csv(path, s) : read_discs_hdf5(path), s, L, path);
  check_pile_fits(s, L, d.size(), "initial.file", path + " (" + std::to_string(d.size()) + " discs)");
  check_file_discs_apart(d, L, s.guards.max_overlap, path);
  return d;
}

}  // namespace chute
