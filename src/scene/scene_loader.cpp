// Scene loading: YAML text -> validated, fully resolved Scene.
//
// The only file that includes yaml-cpp. Validation is driven by one table (`schema()`), one
// descriptor per leaf key: dotted path, value kind, presence/default, valid range, unit, and an
// accessor into Scene. Everything else (defaults, type and range checks, the resolved YAML,
// describe_schema) walks that table. Rules that tie several keys together live in the
// "cross-key rules" section below.
//
// YAML dialect notes (documented in describe_schema() as well):
//  - numbers must be plain (unquoted) scalars in YAML 1.2 core syntax (.inf/.nan are recognised
//    and then rejected because every number here must be finite); a nonzero number must be a
//    normal double (|x| >= 2.2e-308): a subnormal one passes "> 0" but is a zero to arithmetic
//    (dt^2, 1/dt) and would make a run that silently computes nothing, or infinities;
//  - integers are plain decimal digits with an optional sign (no 1e3, 0x10, 3.0);
//  - booleans are exactly `true` or `false` (YAML 1.1 yes/no/on/off are not booleans here);
//  - a scene file is one YAML document, UTF-8 without NUL bytes, at most 1 MiB, and a regular
//    file (a FIFO or a device would block or never end).

#include "scene/scene_loader.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "core/contact_laws.hpp"
#include "core/errors.hpp"
#include "core/file_kind.hpp"
#include "core/format.hpp"
#include "core/normal_collision.hpp"
#include "core/radius_maths.hpp"

namespace chute {
namespace {

// ---------------------------------------------------------------------------------------------
// Enum names (the single source for to_string, parsing and the list of valid choices)

template <class E>
struct NamedValue {
  E value;
  std::string_view name;
};

constexpr std::array<NamedValue<BedType>, 4> kBedTypeNames{{
    {BedType::smooth, "smooth"},
    {BedType::rough, "rough"},
    {BedType::flat, "flat"},
    {BedType::none, "none"},
}};
constexpr std::array<NamedValue<BedEffectiveMass>, 3> kBedEffectiveMassNames{{
    {BedEffectiveMass::same_as_flow, "same_as_flow"},
    {BedEffectiveMass::infinite_mass, "infinite_mass"},
    {BedEffectiveMass::half_flow_mass, "half_flow_mass"},
}};
constexpr std::array<NamedValue<DampingPhase>, 2> kDampingPhaseNames{{
    {DampingPhase::always, "always"},
    {DampingPhase::closing, "closing"},
}};
constexpr std::array<NamedValue<SlipReading>, 2> kSlipReadingNames{{
    {SlipReading::physical, "physical"},
    {SlipReading::as_printed, "as_printed"},
}};
constexpr std::array<NamedValue<CoulombCap>, 2> kCoulombCapNames{{
    {CoulombCap::total_normal_force, "total_normal_force"},
    {CoulombCap::elastic_normal_force, "elastic_normal_force"},
}};
constexpr std::array<NamedValue<LeverArm>, 2> kLeverArmNames{{
    {LeverArm::contact_point, "contact_point"},
    {LeverArm::radius, "radius"},
}};
constexpr std::array<NamedValue<FrictionLaw>, 3> kFrictionLawNames{{
    {FrictionLaw::none, "none"},
    {FrictionLaw::haff_werner, "haff_werner"},
    {FrictionLaw::cundall_strack, "cundall_strack"},
}};
constexpr std::array<NamedValue<RollingLaw>, 3> kRollingLawNames{{
    {RollingLaw::none, "none"},
    {RollingLaw::constant_torque, "constant_torque"},
    {RollingLaw::viscous, "viscous"},
}};
constexpr std::array<NamedValue<IntegratorKind>, 4> kIntegratorNames{{
    {IntegratorKind::gear_3_16, "gear-3/16"},
    {IntegratorKind::gear_3_20, "gear-3/20"},
    {IntegratorKind::velocity_verlet, "velocity-verlet"},
    {IntegratorKind::verlet_exact_damping, "verlet-exact-damping"},
}};
constexpr std::array<NamedValue<ContactOnset>, 2> kContactOnsetNames{{
    {ContactOnset::sampled, "sampled"},
    {ContactOnset::resolved, "resolved"},
}};
constexpr std::array<NamedValue<InitialKind>, 2> kInitialKindNames{{
    {InitialKind::lattice, "lattice"},
    {InitialKind::file, "file"},
}};
constexpr std::array<NamedValue<GuardAction>, 2> kGuardActionNames{{
    {GuardAction::stop, "stop"},
    {GuardAction::warn, "warn"},
}};
// `single` is a plain number in a scene, not a distribution name (the first entry is skipped
// where the names of particles.radius.distribution are listed).
constexpr std::array<NamedValue<RadiusLaw>, 5> kRadiusLawNames{{
    {RadiusLaw::single, "single"},
    {RadiusLaw::uniform, "uniform"},
    {RadiusLaw::normal, "normal"},
    {RadiusLaw::lognormal, "lognormal"},
    {RadiusLaw::bidisperse, "bidisperse"},
}};
constexpr std::array<NamedValue<FractionBasis>, 2> kFractionBasisNames{{
    {FractionBasis::number, "number"},
    {FractionBasis::volume, "volume"},
}};

// Overloads on the enum type (the argument only selects the table).
constexpr std::span<const NamedValue<BedType>> names_of(BedType) { return kBedTypeNames; }
constexpr std::span<const NamedValue<BedEffectiveMass>> names_of(BedEffectiveMass) {
  return kBedEffectiveMassNames;
}
constexpr std::span<const NamedValue<FrictionLaw>> names_of(FrictionLaw) { return kFrictionLawNames; }
constexpr std::span<const NamedValue<DampingPhase>> names_of(DampingPhase) { return kDampingPhaseNames; }
constexpr std::span<const NamedValue<SlipReading>> names_of(SlipReading) { return kSlipReadingNames; }
constexpr std::span<const NamedValue<CoulombCap>> names_of(CoulombCap) { return kCoulombCapNames; }
constexpr std::span<const NamedValue<LeverArm>> names_of(LeverArm) { return kLeverArmNames; }
constexpr std::span<const NamedValue<RollingLaw>> names_of(RollingLaw) { return kRollingLawNames; }
constexpr std::span<const NamedValue<IntegratorKind>> names_of(IntegratorKind) { return kIntegratorNames; }
constexpr std::span<const NamedValue<ContactOnset>> names_of(ContactOnset) { return kContactOnsetNames; }
constexpr std::span<const NamedValue<InitialKind>> names_of(InitialKind) { return kInitialKindNames; }
constexpr std::span<const NamedValue<GuardAction>> names_of(GuardAction) { return kGuardActionNames; }
constexpr std::span<const NamedValue<RadiusLaw>> names_of(RadiusLaw) { return kRadiusLawNames; }
constexpr std::span<const NamedValue<FractionBasis>> names_of(FractionBasis) { return kFractionBasisNames; }
constexpr std::array<NamedValue<CgKernel>, 3> kCgKernelNames{{
    {CgKernel::heaviside, "heaviside"},
    {CgKernel::gaussian, "gaussian"},
    {CgKernel::lucy, "lucy"},
}};
constexpr std::span<const NamedValue<CgKernel>> names_of(CgKernel) { return kCgKernelNames; }

template <class E>
std::string name_of(E value) {
  for (const auto& named : names_of(value)) {
    if (named.value == value) return std::string(named.name);
  }
  throw std::logic_error("enumerator without a name");
}

template <class E>
E value_named(std::string_view name) {
  for (const auto& named : names_of(E{})) {
    if (named.name == name) return named.value;
  }
  throw std::logic_error("unchecked choice '" + std::string(name) + "'");
}

template <class E>
std::vector<std::string_view> choice_names() {
  std::vector<std::string_view> names;
  for (const auto& named : names_of(E{})) names.push_back(named.name);
  return names;
}

}  // namespace

std::string to_string(BedType value) { return name_of(value); }
std::string to_string(BedEffectiveMass value) { return name_of(value); }
std::string to_string(FrictionLaw value) { return name_of(value); }
std::string to_string(DampingPhase value) { return name_of(value); }
std::string to_string(SlipReading value) { return name_of(value); }
std::string to_string(CoulombCap value) { return name_of(value); }
std::string to_string(LeverArm value) { return name_of(value); }
std::string to_string(RollingLaw value) { return name_of(value); }
std::string to_string(GuardAction value) { return name_of(value); }
std::string to_string(IntegratorKind value) { return name_of(value); }
std::string to_string(ContactOnset value) { return name_of(value); }
std::string to_string(InitialKind value) { return name_of(value); }
std::string to_string(RadiusLaw value) { return name_of(value); }
std::string to_string(FractionBasis value) { return name_of(value); }
std::string to_string(CgKernel value) { return name_of(value); }

namespace {

constexpr std::size_t kMaxSceneBytes = 1024 * 1024;
constexpr double kInfinity = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Small text helpers

// Shortest text that reads back to exactly the same double.
std::string format_exact(double value) {
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

// Six significant digits, for derived values quoted in messages.
std::string format_brief(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}

std::string_view section_of(std::string_view path) {
  const auto dot = path.find('.');
  return dot == std::string_view::npos ? std::string_view{} : path.substr(0, dot);
}

std::string_view leaf_of(std::string_view path) {
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? path : path.substr(dot + 1);
}

std::string join(const std::vector<std::string_view>& parts, std::string_view separator) {
  std::string text;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) text += separator;
    text += parts[i];
  }
  return text;
}

std::string trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t");
  return std::string(text.substr(first, last - first + 1));
}

// "scene.yaml:3" or just "scene.yaml" when there is no line.
std::string at_line(const std::string& source, int line) {
  return line > 0 ? source + ":" + std::to_string(line) : source;
}

// Levenshtein distance with adjacent transpositions counted as one edit ("angel" -> "angle").
std::size_t edit_distance(std::string_view a, std::string_view b) {
  const std::size_t width = b.size() + 1;
  std::vector<std::size_t> d((a.size() + 1) * width);
  const auto at = [&](std::size_t i, std::size_t j) -> std::size_t& { return d[i * width + j]; };
  for (std::size_t i = 0; i <= a.size(); ++i) at(i, 0) = i;
  for (std::size_t j = 0; j <= b.size(); ++j) at(0, j) = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t substitution = at(i - 1, j - 1) + (a[i - 1] == b[j - 1] ? 0 : 1);
      at(i, j) = std::min({at(i - 1, j) + 1, at(i, j - 1) + 1, substitution});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        at(i, j) = std::min(at(i, j), at(i - 2, j - 2) + 1);
      }
    }
  }
  return at(a.size(), b.size());
}

// Offset of the first byte that breaks UTF-8 (overlong forms, surrogates and code points
// above U+10FFFF included), or nullopt when the text is valid.
std::optional<std::size_t> first_invalid_utf8(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size()) {
    const auto lead = static_cast<unsigned char>(text[i]);
    std::size_t length = 0;
    unsigned char min_second = 0x80;
    unsigned char max_second = 0xBF;
    if (lead < 0x80) {
      length = 1;
    } else if (lead >= 0xC2 && lead <= 0xDF) {
      length = 2;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      length = 3;
      if (lead == 0xE0) min_second = 0xA0;  // overlong
      if (lead == 0xED) max_second = 0x9F;  // surrogates
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      length = 4;
      if (lead == 0xF0) min_second = 0x90;  // overlong
      if (lead == 0xF4) max_second = 0x8F;  // above U+10FFFF
    } else {
      return i;
    }
    if (i + length > text.size()) return i;
    for (std::size_t k = 1; k < length; ++k) {
      const auto byte = static_cast<unsigned char>(text[i + k]);
      const unsigned char lo = k == 1 ? min_second : 0x80;
      const unsigned char hi = k == 1 ? max_second : 0xBF;
      if (byte < lo || byte > hi) return i + k;
    }
    i += length;
  }
  return std::nullopt;
}

int line_at_offset(std::string_view text, std::size_t offset) {
  return 1 +
         static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(offset), '\n'));
}

std::string hex_byte(unsigned char byte) {
  constexpr std::string_view digits = "0123456789abcdef";
  return std::string("0x") + digits[byte >> 4] + digits[byte & 0xF];
}

// ---------------------------------------------------------------------------------------------
// Number syntax (YAML 1.2 core schema)

struct ParsedInteger {
  bool negative = false;
  std::uint64_t magnitude = 0;
  bool overflow = false;  // more than 2^64 - 1 in magnitude
};

std::optional<ParsedInteger> parse_integer(std::string_view text) {
  ParsedInteger parsed;
  if (!text.empty() && (text[0] == '+' || text[0] == '-')) {
    parsed.negative = text[0] == '-';
    text.remove_prefix(1);
  }
  if (text.empty() || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return std::nullopt;
  }
  const auto result = std::from_chars(text.data(), text.data() + text.size(), parsed.magnitude);
  parsed.overflow = result.ec == std::errc::result_out_of_range;
  return parsed;
}

std::optional<long> to_long(const ParsedInteger& parsed) {
  constexpr auto max_long = static_cast<std::uint64_t>(std::numeric_limits<long>::max());
  if (parsed.overflow) return std::nullopt;
  if (!parsed.negative) {
    if (parsed.magnitude > max_long) return std::nullopt;
    return static_cast<long>(parsed.magnitude);
  }
  if (parsed.magnitude > max_long + 1) return std::nullopt;
  if (parsed.magnitude == max_long + 1) return std::numeric_limits<long>::min();
  return -static_cast<long>(parsed.magnitude);
}

std::size_t count_digits(std::string_view text, std::size_t from) {
  std::size_t end = from;
  while (end < text.size() && text[end] >= '0' && text[end] <= '9') ++end;
  return end - from;
}

// [-+]? ( \.[0-9]+ | [0-9]+ ( \.[0-9]* )? ) ( [eE] [-+]? [0-9]+ )?
bool is_decimal_number(std::string_view text) {
  std::size_t i = 0;
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
  const std::size_t integer_digits = count_digits(text, i);
  i += integer_digits;
  std::size_t fraction_digits = 0;
  if (i < text.size() && text[i] == '.') {
    fraction_digits = count_digits(text, i + 1);
    i += 1 + fraction_digits;
  }
  if (integer_digits + fraction_digits == 0) return false;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    const std::size_t exponent_digits = count_digits(text, i);
    if (exponent_digits == 0) return false;
    i += exponent_digits;
  }
  return i == text.size();
}

std::optional<double> special_float(std::string_view text) {
  constexpr std::array<std::string_view, 3> infinities{".inf", ".Inf", ".INF"};
  constexpr std::array<std::string_view, 3> nans{".nan", ".NaN", ".NAN"};
  if (std::find(nans.begin(), nans.end(), text) != nans.end())
    return std::numeric_limits<double>::quiet_NaN();
  double sign = 1.0;
  if (!text.empty() && (text[0] == '+' || text[0] == '-')) {
    sign = text[0] == '-' ? -1.0 : 1.0;
    text.remove_prefix(1);
  }
  if (std::find(infinities.begin(), infinities.end(), text) != infinities.end()) return sign * kInfinity;
  return std::nullopt;
}

// A number, possibly non-finite (values too large for a double come back as infinities and
// values too small as NaN, so that both are rejected as "not a finite number").
std::optional<double> parse_real(std::string_view text) {
  if (auto special = special_float(text)) return special;
  if (!is_decimal_number(text)) return std::nullopt;
  if (text[0] == '+') text.remove_prefix(1);
  double value = 0.0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
  if (result.ec == std::errc::result_out_of_range) return std::numeric_limits<double>::quiet_NaN();
  if (result.ec != std::errc{} || result.ptr != text.data() + text.size()) return std::nullopt;
  return value;
}

// ---------------------------------------------------------------------------------------------
// Where a value came from

enum class Origin { file, override_arg, default_value };

struct Entry {
  std::string key;      // dotted path
  YAML::Node node;      // the value
  std::string written;  // the value as the user wrote it
  Origin origin = Origin::file;
  int line = 0;        // 1-based line in the scene file; 0 for --set and defaults
  std::string source;  // scene source name

  // Message prefix naming source, line, key and value.
  std::string where() const {
    switch (origin) {
      case Origin::file:
        return at_line(source, line) + ": " + key + " = " + written;
      case Origin::override_arg:
        return "--set " + key + "=" + written;
      case Origin::default_value:
        return source + ": " + key + " = " + written + " (default)";
    }
    return key;
  }
  // Short reference for messages about another key.
  std::string location() const {
    switch (origin) {
      case Origin::file:
        return "line " + std::to_string(line);
      case Origin::override_arg:
        return "--set";
      case Origin::default_value:
        return "default";
    }
    return {};
  }
};

struct Resolution {
  Scene scene;
  std::optional<double> end_time;                     // integration.end_time when given
  std::optional<double> energy_every;                 // output.energy_every when given, s
  std::optional<double> trajectory_every;             // output.trajectory_every when given, s
  std::map<std::string, Entry, std::less<>> entries;  // by dotted path

  const Entry* find(std::string_view path) const {
    const auto it = entries.find(path);
    return it == entries.end() ? nullptr : &it->second;
  }
  const Entry& at(std::string_view path) const {
    const Entry* entry = find(path);
    if (entry == nullptr) throw std::logic_error("no entry for " + std::string(path));
    return *entry;
  }
};

struct LoadContext {
  std::string source;                   // file name as given, or the text's source name
  std::filesystem::path relative_base;  // absolute directory for relative initial.file paths
};

[[noreturn]] void fail(const Entry& entry, const std::string& problem) {
  throw SceneError(entry.key, entry.line, entry.where() + ": " + problem);
}

// ---------------------------------------------------------------------------------------------
// The schema table

// radius: a positive number, or a distribution mapping (particles.radius).
enum class ValueKind { real, integer, unsigned64, boolean, choice, text, radius };
enum class Presence { defaulted, required, conditional };

using Value = std::variant<double, long, std::uint64_t, bool, std::string, RadiusDistribution>;

struct RealRange {
  double lo = -kInfinity;
  double hi = kInfinity;
  bool lo_inclusive = false;
  bool hi_inclusive = false;

  bool contains(double x) const {
    return (lo_inclusive ? x >= lo : x > lo) && (hi_inclusive ? x <= hi : x < hi);
  }
};
constexpr RealRange open_interval(double lo, double hi) { return {lo, hi, false, false}; }
constexpr RealRange above(double lo) { return {lo, kInfinity, false, false}; }
constexpr RealRange at_least(double lo) { return {lo, kInfinity, true, false}; }
constexpr RealRange above_up_to(double lo, double hi) { return {lo, hi, false, true}; }
constexpr RealRange closed_interval(double lo, double hi) { return {lo, hi, true, true}; }

struct IntRange {
  long lo = std::numeric_limits<long>::min();
  long hi = std::numeric_limits<long>::max();
};
constexpr IntRange integers_from(long lo) { return {lo, std::numeric_limits<long>::max()}; }
constexpr IntRange integers_between(long lo, long hi) { return {lo, hi}; }

struct Accessor {
  void (*apply)(Resolution&, const Value&);    // store a checked value
  std::optional<Value> (*read)(const Scene&);  // value for resolved_yaml; nullopt: not written
};

struct KeyDescriptor {
  std::string_view path{};
  ValueKind kind = ValueKind::real;
  Presence presence = Presence::defaulted;
  std::string_view default_yaml{};  // with Presence::defaulted
  std::string_view unit{};          // "" for pure numbers and words
  RealRange real{};
  IntRange integer{};
  std::vector<std::string_view> choices{};
  std::string_view rule{};  // constraint involving other keys, in words
  Accessor access{};
};

// clang-format off
void store(double& field, const Value& value) { field = std::get<double>(value); }
void store(long& field, const Value& value) { field = std::get<long>(value); }
void store(std::uint64_t& field, const Value& value) { field = std::get<std::uint64_t>(value); }
void store(bool& field, const Value& value) { field = std::get<bool>(value); }
void store(std::string& field, const Value& value) { field = std::get<std::string>(value); }
template <class E>
  requires std::is_enum_v<E>
void store(E& field, const Value& value) { field = value_named<E>(std::get<std::string>(value)); }

Value as_value(double field) { return field; }
Value as_value(long field) { return field; }
Value as_value(std::uint64_t field) { return field; }
Value as_value(bool field) { return field; }
Value as_value(const std::string& field) { return field; }
template <class E>
  requires std::is_enum_v<E>
Value as_value(E field) { return to_string(field); }

// Accessor for a Scene member reached through a chain of member pointers, e.g.
// SceneField<&Scene::chute, &Scene::Chute::angle_deg> reaches scene.chute.angle_deg.
template <auto... Members>
struct SceneField {
  static void apply(Resolution& resolution, const Value& value) {
    store((resolution.scene .* ... .* Members), value);
  }
  static std::optional<Value> read(const Scene& scene) { return as_value((scene .* ... .* Members)); }
};
// clang-format on
template <auto... Members>
constexpr Accessor field() {
  return {SceneField<Members...>::apply, SceneField<Members...>::read};
}

// initial.file: written to the resolved YAML only when it is used.
constexpr Accessor initial_file_access() {
  return {[](Resolution& r, const Value& value) { r.scene.initial.file = std::get<std::string>(value); },
          [](const Scene& scene) -> std::optional<Value> {
            if (scene.initial.kind != InitialKind::file) return std::nullopt;
            return Value{scene.initial.file};
          }};
}

// A key written to the resolved YAML only while `written(scene)` holds: keys of a law the scene
// does not use, and constants the scene gave in their physical form instead, stay out (so that
// the resolved scene loads again as it was, and scenes that never name them read as before).
template <auto Written, auto... Members>
constexpr Accessor field_if() {
  return {SceneField<Members...>::apply, [](const Scene& scene) -> std::optional<Value> {
            if (!Written(scene)) return std::nullopt;
            return SceneField<Members...>::read(scene);
          }};
}
bool stiffness_written(const Scene& s) { return !given(s.contact.contact_time); }
bool cg_width_written(const Scene& s) { return s.coarse_grain.kernel != CgKernel::heaviside; }
bool gamma_N_written(const Scene& s) {
  return !given(s.contact.restitution) && s.contact.normal_law != TsujiHertzNormal::scene_name;
}
bool restitution_written(const Scene& s) { return given(s.contact.restitution); }
bool contact_time_written(const Scene& s) { return given(s.contact.contact_time); }
bool impact_speed_written(const Scene& s) { return given(s.contact.impact_speed); }
bool viscous_friction_written(const Scene& s) { return s.effects.friction != FrictionLaw::cundall_strack; }
bool spring_written(const Scene& s) { return s.effects.friction == FrictionLaw::cundall_strack; }
bool rolling_written(const Scene& s) { return s.effects.rolling != RollingLaw::none; }
bool mu_R_written(const Scene& s) { return s.effects.rolling == RollingLaw::constant_torque; }
bool eta_R_written(const Scene& s) { return s.effects.rolling == RollingLaw::viscous; }
// particles.radius: a number is R itself (every disc alike, the resolved YAML writes the number
// back); a distribution sets R to its smallest radius and is written back as its mapping.
constexpr Accessor particles_radius_access() {
  return {[](Resolution& r, const Value& value) {
            Scene::Particles& p = r.scene.particles;
            if (const auto* distribution = std::get_if<RadiusDistribution>(&value)) {
              p.distribution = *distribution;
              p.radius = distribution->smallest();
            } else {
              p.distribution = RadiusDistribution{};
              p.radius = std::get<double>(value);
            }
          },
          [](const Scene& scene) -> std::optional<Value> {
            if (scene.particles.distribution.is_single()) return Value{scene.particles.radius};
            return Value{scene.particles.distribution};
          }};
}

// integration.end_time has no Scene field: it becomes integration.steps.
constexpr Accessor end_time_access() {
  return {[](Resolution& r, const Value& value) { r.end_time = std::get<double>(value); },
          [](const Scene&) -> std::optional<Value> { return std::nullopt; }};
}

// A cadence in simulated time has no Scene field either: it becomes its output's step interval.
template <std::optional<double> Resolution::*Every>
constexpr Accessor cadence_access() {
  return {[](Resolution& r, const Value& value) { r.*Every = std::get<double>(value); },
          [](const Scene&) -> std::optional<Value> { return std::nullopt; }};
}

// Each output's cadence is given in steps or in seconds, not both; an override of one form
// replaces the other form from the file, as integration.steps and end_time do.
struct CadencePair {
  std::string_view interval;
  std::string_view every;
  std::optional<double> Resolution::*seconds;
  long Scene::Output::*steps;
};
constexpr std::array kCadences{
    CadencePair{"output.energy_interval", "output.energy_every", &Resolution::energy_every,
                &Scene::Output::energy_interval},
    CadencePair{"output.trajectory_interval", "output.trajectory_every", &Resolution::trajectory_every,
                &Scene::Output::trajectory_interval},
};
constexpr std::string_view kCadenceRule =
    "converted to steps = llround(every / dt), at least 1 (check prints the cadence it gives); 0 turns the output "
    "off; give at most one of the two forms of an output (an override of one replaces the other from the file)";

constexpr std::string_view kRoughBedRule =
    "with bed.type rough: radius_ratio < 0.8, because the periodic fit of the rough bed needs "
    "2*sqrt(R_S(R+R_S)) - R_S > 2 R_S";
constexpr std::string_view kDisturbanceRule =
    "disturbance_R < (spacing_R - 2)/2, so that neighbouring lattice discs cannot start overlapping (with a "
    "particles.radius distribution: (spacing_R - 2 r_max/R)/2)";
constexpr std::string_view kFirstRowRule =
    "with a lattice start and bed.type not none: first_row_height_R - disturbance_R > 1 + "
    "bed.radius_ratio (r_max/R + radius_ratio with a particles.radius distribution), i.e. the lowest row starts "
    "clear of the bed discs/wall";
constexpr std::string_view kRadiusRule =
    "a number: every disc has radius R; a mapping: radii drawn from seed, R = the smallest radius (min, or small), "
    "a disc's mass M (r/R)^2; lattice start only";
constexpr std::string_view kStiffnessRule =
    "default 100 for hertz; required by linear and hertz_tsuji unless contact.contact_time is given instead";
constexpr std::string_view kStepsRule = "give exactly one of integration.steps and integration.end_time";
// The cell list numbers the chute's columns (about L / 2R) in 32 bits, so L / R stays far below
// 2^32; 1e9 also keeps R >= 1e-9 L, the smallest disc a start file may hold (setup/initial_state).
constexpr double kMaxLengthR = 1e9;
constexpr std::string_view kLengthRule =
    "the bed this length needs must also fit in the machine's memory (checked before the run starts)";
// The lattice's heights and the first impact's fall are computed in double precision: 1e6 R
// keeps a drop, its speed and the Hertz time of that impact far from overflow and round-off.
constexpr double kMaxFirstRowR = 1e6;

const std::vector<KeyDescriptor>& schema() {
  using S = Scene;
  static const std::vector<KeyDescriptor> table = {
      {.path = "chute.angle_deg",
       .kind = ValueKind::real,
       .presence = Presence::required,
       .unit = "degrees",
       .real = open_interval(-90, 90),
       .access = field<&S::chute, &S::Chute::angle_deg>()},
      {.path = "chute.length_R",
       .default_yaml = "50",
       .unit = "units of R",
       .real = closed_interval(4, kMaxLengthR),
       .rule = kLengthRule,
       .access = field<&S::chute, &S::Chute::length_R>()},
      {.path = "chute.gravity",
       .default_yaml = "9.81",
       .unit = "m/s^2",
       .real = at_least(0),
       .access = field<&S::chute, &S::Chute::gravity>()},

      {.path = "bed.type",
       .kind = ValueKind::choice,
       .presence = Presence::required,
       .choices = choice_names<BedType>(),
       .access = field<&S::bed, &S::Bed::type>()},
      {.path = "bed.radius_ratio",
       .default_yaml = "0.66",
       .unit = "R_S/R",
       .real = above_up_to(0, 1),
       .rule = kRoughBedRule,
       .access = field<&S::bed, &S::Bed::radius_ratio>()},
      {.path = "bed.effective_mass",
       .kind = ValueKind::choice,
       .default_yaml = "same_as_flow",
       .choices = choice_names<BedEffectiveMass>(),
       .rule = "the bed's mass in eq. 7: same_as_flow M_eff = M_i M/(M_i + M) (the paper), infinite_mass M_eff = "
               "M_i, half_flow_mass M_eff = M_i (M/2)/(M_i + M/2)",
       .access = field<&S::bed, &S::Bed::effective_mass>()},
      {.path = "bed.friction",
       .kind = ValueKind::boolean,
       .default_yaml = "true",
       .rule = "false: bed contacts carry no tangential force (a frictionless bed); needs effects.friction "
               "haff_werner and no rolling resistance",
       .access = field<&S::bed, &S::Bed::friction>()},

      {.path = "particles.count",
       .kind = ValueKind::integer,
       .default_yaml = "400",
       .unit = "discs",
       .integer = integers_between(1, 100'000'000),
       .rule = "with initial.kind file the file's row count is used; the run must fit in the machine's memory "
               "(checked before it starts)",
       .access = field<&S::particles, &S::Particles::count>()},
      {.path = "particles.radius",
       .kind = ValueKind::radius,
       .default_yaml = "10",
       .unit = "m",
       .real = above(0),
       .rule = kRadiusRule,
       .access = particles_radius_access()},
      {.path = "particles.mass",
       .default_yaml = "1",
       .unit = "kg",
       .real = above(0),
       .access = field<&S::particles, &S::Particles::mass>()},
      {.path = "particles.inertia_factor",
       .default_yaml = "0.5",
       .unit = "I / (M R^2)",
       .real = above_up_to(0, 1),
       .access = field<&S::particles, &S::Particles::inertia_factor>()},

      {.path = "contact.normal_law",
       .kind = ValueKind::choice,
       .default_yaml = "hertz",
       .choices = {RegisteredNormalLaws::names.begin(), RegisteredNormalLaws::names.end()},
       .rule = "hertz: eq. 4, F_N = k_N xi^{3/2} + gamma_N M_eff dxi/dt; linear: F_N = k_N xi + gamma_N M_eff "
               "dxi/dt; hertz_tsuji: F_N = k_N xi^{3/2} + alpha sqrt(M_eff k_N) xi^{1/4} dxi/dt, alpha from "
               "contact.restitution (damping terms with effects.normal_damping)",
       .access = field<&S::contact, &S::Contact::normal_law>()},
      {.path = "contact.k_N",
       .default_yaml = "100",
       .unit = "N/m^1.5 (N/m linear)",
       .real = above(0),
       .rule = kStiffnessRule,
       .access = field_if<stiffness_written, &S::contact, &S::Contact::k_N>()},
      {.path = "contact.gamma_N",
       .default_yaml = "1000",
       .unit = "1/s",
       .real = at_least(0),
       .rule = "hertz and linear; or give contact.restitution instead",
       .access = field_if<gamma_N_written, &S::contact, &S::Contact::gamma_N>()},
      {.path = "contact.restitution",
       .presence = Presence::conditional,
       .real = above_up_to(0, 1),
       .rule = "e of a head-on collision of two flow discs (M_eff = M/2), instead of gamma_N; required by "
               "hertz_tsuji; needs effects.normal_damping unless 1",
       .access = field_if<restitution_written, &S::contact, &S::Contact::restitution>()},
      {.path = "contact.contact_time",
       .presence = Presence::conditional,
       .unit = "s",
       .real = above(0),
       .rule = "duration of that collision, instead of k_N; needs contact.restitution",
       .access = field_if<contact_time_written, &S::contact, &S::Contact::contact_time>()},
      {.path = "contact.impact_speed",
       .presence = Presence::conditional,
       .unit = "m/s",
       .real = above(0),
       .rule = "the speed at which restitution and contact_time hold; Hertz laws only (the linear law's do "
               "not depend on it); needed by hertz with restitution, and with contact_time",
       .access = field_if<impact_speed_written, &S::contact, &S::Contact::impact_speed>()},
      {.path = "contact.gamma_S",
       .default_yaml = "300",
       .unit = "1/s",
       .real = at_least(0),
       .rule = "effects.friction haff_werner",
       .access = field_if<viscous_friction_written, &S::contact, &S::Contact::gamma_S>()},
      {.path = "contact.mu",
       .default_yaml = "0.5",
       .real = at_least(0),
       .access = field<&S::contact, &S::Contact::mu>()},
      {.path = "contact.k_T",
       .presence = Presence::conditional,
       .unit = "N/m",
       .real = above(0),
       .rule = "required by effects.friction cundall_strack: the tangential spring",
       .access = field_if<spring_written, &S::contact, &S::Contact::k_T>()},
      {.path = "contact.gamma_T",
       .presence = Presence::conditional,
       .unit = "1/s",
       .real = at_least(0),
       .rule = "effects.friction cundall_strack: tangential dashpot gamma_T M_eff v_t (default 0)",
       .access = field_if<spring_written, &S::contact, &S::Contact::gamma_T>()},
      {.path = "contact.mu_R",
       .presence = Presence::conditional,
       .real = at_least(0),
       .rule = "required by effects.rolling_resistance constant_torque: torque mu_R R_eff |F_N|",
       .access = field_if<mu_R_written, &S::contact, &S::Contact::mu_R>()},
      {.path = "contact.eta_R",
       .presence = Presence::conditional,
       .unit = "N m s",
       .real = at_least(0),
       .rule = "required by effects.rolling_resistance viscous: torque eta_R |w_i - w_j|",
       .access = field_if<eta_R_written, &S::contact, &S::Contact::eta_R>()},

      {.path = "effects.normal_damping",
       .kind = ValueKind::boolean,
       .default_yaml = "false",
       .rule = "true: the damping term gamma_N M_eff dxi/dt of eq. 4 (false: elastic Hertz contacts)",
       .access = field<&S::effects, &S::Effects::normal_damping>()},
      {.path = "effects.clamp_normal_force",
       .kind = ValueKind::boolean,
       .default_yaml = "false",
       .rule = "true: F_N >= 0, no attraction while discs separate; needs effects.normal_damping (only the "
               "damping can make F_N negative)",
       .access = field<&S::effects, &S::Effects::clamp_normal_force>()},
      {.path = "effects.normal_damping_while",
       .kind = ValueKind::choice,
       .default_yaml = "always",
       .choices = choice_names<DampingPhase>(),
       .rule = "always: eq. 4's damping on every overlap rate, as written; closing: only while dxi/dt > 0 (no "
               "damping while discs separate); needs effects.normal_damping",
       .access = field<&S::effects, &S::Effects::damping_phase>()},
      {.path = "effects.slip_velocity",
       .kind = ValueKind::choice,
       .default_yaml = "physical",
       .choices = choice_names<SlipReading>(),
       .rule = "physical: v_t = (v_i - v_j).t - (l_i w_i + l_j w_j); as_printed: eq. 6's rotation term "
               "l (w_i - w_j); needs effects.friction",
       .access = field<&S::effects, &S::Effects::slip>()},
      {.path = "effects.coulomb_cap",
       .kind = ValueKind::choice,
       .default_yaml = "total_normal_force",
       .choices = choice_names<CoulombCap>(),
       .rule = "the F_N of the Coulomb cap mu |F_N|: the total normal force (damping included), or its elastic "
               "part k_N xi^{3/2}; needs effects.friction",
       .access = field<&S::effects, &S::Effects::coulomb_cap>()},
      {.path = "effects.lever_arm",
       .kind = ValueKind::choice,
       .default_yaml = "contact_point",
       .choices = choice_names<LeverArm>(),
       .rule = "contact_point: r - xi/2, the two levers adding up to the centre distance; radius: r, as eq. 6 "
               "writes R; needs effects.friction",
       .access = field<&S::effects, &S::Effects::lever_arm>()},
      {.path = "effects.friction",
       .kind = ValueKind::choice,
       .default_yaml = "none",
       .choices = choice_names<FrictionLaw>(),
       .rule = "haff_werner: eq. 5, F_S = -sign(v_t) min(gamma_S M_eff |v_t|, mu |F_N|); cundall_strack: a "
               "tangential spring k_T with history (and dashpot gamma_T), truncated at mu |F_N|",
       .access = field<&S::effects, &S::Effects::friction>()},
      {.path = "effects.rolling_resistance",
       .kind = ValueKind::choice,
       .default_yaml = "none",
       .choices = choice_names<RollingLaw>(),
       .rule = "constant_torque (contact.mu_R) or viscous (contact.eta_R): a torque against w_i - w_j; needs "
               "effects.friction",
       .access = field_if<rolling_written, &S::effects, &S::Effects::rolling>()},
      {.path = "effects.rotation",
       .kind = ValueKind::boolean,
       .presence = Presence::conditional,
       .rule = "follows effects.friction when not given: discs rotate exactly when friction can spin them",
       .access = field<&S::effects, &S::Effects::rotation>()},
      {.path = "effects.gravity",
       .kind = ValueKind::boolean,
       .default_yaml = "false",
       .rule = "true: gravity of magnitude chute.gravity along eqs. 1-2",
       .access = field<&S::effects, &S::Effects::gravity>()},

      {.path = "initial.kind",
       .kind = ValueKind::choice,
       .default_yaml = "lattice",
       .choices = choice_names<InitialKind>(),
       .access = field<&S::initial, &S::Initial::kind>()},
      {.path = "initial.spacing_R",
       .default_yaml = "2.2",
       .unit = "units of R",
       .real = above(2),
       .rule = "with a particles.radius distribution: spacing_R > 2 r_max/R, two of its largest discs",
       .access = field<&S::initial, &S::Initial::spacing_R>()},
      {.path = "initial.disturbance_R",
       .default_yaml = "0.05",
       .unit = "units of R",
       .real = at_least(0),
       .rule = kDisturbanceRule,
       .access = field<&S::initial, &S::Initial::disturbance_R>()},
      {.path = "initial.first_row_height_R",
       .default_yaml = "2.5",
       .unit = "units of R",
       .real = closed_interval(-kMaxFirstRowR, kMaxFirstRowR),
       .rule = kFirstRowRule,
       .access = field<&S::initial, &S::Initial::first_row_height_R>()},
      {.path = "initial.file",
       .kind = ValueKind::text,
       .presence = Presence::conditional,
       .rule = "required when initial.kind is file, not allowed when it is lattice",
       .access = initial_file_access()},

      {.path = "integration.integrator",
       .kind = ValueKind::choice,
       .default_yaml = "gear-3/16",
       .choices = choice_names<IntegratorKind>(),
       .access = field<&S::integration, &S::Integration::integrator>()},
      {.path = "integration.dt",
       .presence = Presence::required,
       .unit = "s",
       .real = above(0),
       .access = field<&S::integration, &S::Integration::dt>()},
      {.path = "integration.steps",
       .kind = ValueKind::integer,
       .presence = Presence::conditional,
       .unit = "steps",
       .integer = integers_from(0),
       .rule = kStepsRule,
       .access = field<&S::integration, &S::Integration::steps>()},
      {.path = "integration.end_time",
       .presence = Presence::conditional,
       .unit = "s",
       .real = at_least(0),
       .rule = "converted to steps = llround(end_time / dt); give exactly one of "
               "integration.steps and integration.end_time",
       .access = end_time_access()},
      {.path = "integration.contact_onset",
       .kind = ValueKind::choice,
       .default_yaml = "sampled",
       .choices = choice_names<ContactOnset>(),
       .rule = "sampled: the forces at each step's state; resolved: the normal damping scaled by the share of "
               "the step around each force evaluation spent in contact, so that a touch or a release inside a "
               "step costs no first-order error, and velocity-verlet's forces at velocities predicted to their "
               "time (docs/model.md#contact-onset); not with verlet-exact-damping",
       .access = field<&S::integration, &S::Integration::contact_onset>()},

      {.path = "output.energy_interval",
       .kind = ValueKind::integer,
       .default_yaml = "0",
       .unit = "steps",
       .integer = integers_from(0),
       .rule = "0 turns energy output off",
       .access = field<&S::output, &S::Output::energy_interval>()},
      {.path = "output.trajectory_interval",
       .kind = ValueKind::integer,
       .default_yaml = "0",
       .unit = "steps",
       .integer = integers_from(0),
       .rule = "0 turns trajectory output off",
       .access = field<&S::output, &S::Output::trajectory_interval>()},
      {.path = "output.energy_every",
       .presence = Presence::conditional,
       .unit = "s",
       .real = at_least(0),
       .rule = kCadenceRule,
       .access = cadence_access<&Resolution::energy_every>()},
      {.path = "output.trajectory_every",
       .presence = Presence::conditional,
       .unit = "s",
       .real = at_least(0),
       .rule = kCadenceRule,
       .access = cadence_access<&Resolution::trajectory_every>()},
      {.path = "output.flush_interval",
       .kind = ValueKind::integer,
       .default_yaml = "10000",
       .unit = "steps",
       .integer = integers_from(1),
       .access = field<&S::output, &S::Output::flush_interval>()},

      {.path = "profiles.interval",
       .kind = ValueKind::integer,
       .default_yaml = "0",
       .unit = "steps",
       .integer = integers_from(0),
       .rule = "0 turns profiles off; a multiple of clusters.check_interval when clusters are on",
       .access = field<&S::profiles, &S::Profiles::interval>()},
      {.path = "profiles.average",
       .kind = ValueKind::integer,
       .default_yaml = "1",
       .unit = "sampled frames per written profile",
       .integer = integers_between(1, 1'000'000'000),
       .access = field<&S::profiles, &S::Profiles::average>()},
      {.path = "profiles.bin_width_R",
       .default_yaml = "1",
       .unit = "units of R",
       .real = above(0),
       .rule = "at most 100000 bins: height_R / bin_width_R <= 100000",
       .access = field<&S::profiles, &S::Profiles::bin_width_R>()},
      {.path = "profiles.height_R",
       .default_yaml = "80",
       .unit = "units of R",
       .real = above(0),
       .access = field<&S::profiles, &S::Profiles::height_R>()},

      {.path = "coarse_grain.interval",
       .kind = ValueKind::integer,
       .default_yaml = "0",
       .unit = "steps",
       .integer = integers_from(0),
       .rule = "0 turns the coarse-grained fields off",
       .access = field<&S::coarse_grain, &S::CoarseGrain::interval>()},
      {.path = "coarse_grain.average",
       .kind = ValueKind::integer,
       .default_yaml = "1",
       .unit = "sampled frames per written record",
       .integer = integers_between(1, 1'000'000'000),
       .access = field<&S::coarse_grain, &S::CoarseGrain::average>()},
      {.path = "coarse_grain.kernel",
       .kind = ValueKind::choice,
       .default_yaml = "lucy",
       .choices = choice_names<CgKernel>(),
       .access = field<&S::coarse_grain, &S::CoarseGrain::kernel>()},
      {.path = "coarse_grain.width_R",
       .default_yaml = "1",
       .unit = "units of R",
       .real = above(0),
       .rule = "w / R: Lucy's standard deviation, the Gaussian's sigma (cut at 3 w); not used by the heaviside kernel (give no width with it)",
       .access = field_if<cg_width_written, &S::coarse_grain, &S::CoarseGrain::width_R>()},
      {.path = "coarse_grain.bin_width_R",
       .default_yaml = "0.5",
       .unit = "units of R",
       .real = above(0),
       .rule = "at most 100000 bins: height_R / bin_width_R <= 100000",
       .access = field<&S::coarse_grain, &S::CoarseGrain::bin_width_R>()},
      {.path = "coarse_grain.height_R",
       .default_yaml = "80",
       .unit = "units of R",
       .real = above(0),
       .access = field<&S::coarse_grain, &S::CoarseGrain::height_R>()},
      {.path = "coarse_grain.steady_tolerance",
       .default_yaml = "0",
       .unit = "1",
       .real = closed_interval(0, 1),
       .rule = "0: off; a height is steady when its u_x changed by at most tolerance * max|u_x| and its area "
               "fraction by at most tolerance since the previous record",
       .access = field<&S::coarse_grain, &S::CoarseGrain::steady_tolerance>()},
      {.path = "contacts.interval",
       .kind = ValueKind::integer,
       .default_yaml = "0",
       .unit = "steps",
       .integer = integers_from(0),
       .rule = "0 turns the contact output off",
       .access = field<&S::contacts, &S::ContactOutput::interval>()},

      {.path = "clusters.interval",
       .kind = ValueKind::integer,
       .default_yaml = "0",
       .unit = "steps",
       .integer = integers_from(0),
       .rule = "0 turns cluster tracking off; a multiple of clusters.check_interval",
       .access = field<&S::clusters, &S::Clusters::interval>()},
      {.path = "clusters.lambda",
       .default_yaml = "2.2",
       .unit = "linking distance / R",
       .real = above(0),
       .access = field<&S::clusters, &S::Clusters::lambda>()},
      {.path = "clusters.min_steps",
       .kind = ValueKind::integer,
       .default_yaml = "5000",
       .unit = "consecutive steps",
       .integer = integers_from(1),
       .access = field<&S::clusters, &S::Clusters::min_steps>()},
      {.path = "clusters.check_interval",
       .kind = ValueKind::integer,
       .default_yaml = "1",
       .unit = "steps",
       .integer = integers_from(1),
       .rule = "a pair near at two consecutive checks counts as near in between",
       .access = field<&S::clusters, &S::Clusters::check_interval>()},

      {.path = "regime.detect_kink",
       .kind = ValueKind::boolean,
       .default_yaml = "false",
       .rule = "needs output.energy_interval > 0",
       .access = field<&S::regime, &S::Regime::detect_kink>()},
      {.path = "regime.kink_after_time",
       .default_yaml = "10",
       .unit = "s",
       .real = at_least(0),
       .access = field<&S::regime, &S::Regime::kink_after_time>()},
      {.path = "regime.kink_min_slope_ratio",
       .default_yaml = "3",
       .unit = "slope after / slope before",
       .real = at_least(1),
       .access = field<&S::regime, &S::Regime::kink_min_slope_ratio>()},
      {.path = "regime.kink_min_sharpness",
       .default_yaml = "2",
       .unit = "parabola residual / two-line residual",
       .real = at_least(1),
       .access = field<&S::regime, &S::Regime::kink_min_sharpness>()},
      {.path = "regime.steady_tolerance",
       .default_yaml = "0",
       .unit = "relative change of mean kinetic energy",
       .real = at_least(0),
       .rule = "0 turns steady-state detection off; needs output.energy_interval > 0",
       .access = field<&S::regime, &S::Regime::steady_tolerance>()},
      {.path = "regime.steady_window",
       .default_yaml = "10",
       .unit = "s",
       .real = above(0),
       .access = field<&S::regime, &S::Regime::steady_window>()},
      {.path = "regime.stop_at_steady",
       .kind = ValueKind::boolean,
       .default_yaml = "false",
       .rule = "needs regime.steady_tolerance > 0",
       .access = field<&S::regime, &S::Regime::stop_at_steady>()},

      {.path = "guards.max_overlap",
       .default_yaml = "1",
       .unit = "of the smaller radius",
       .real = above(0),
       .rule = "the run stops (or warns) when a contact's overlap exceeds this fraction of the smaller radius",
       .access = field<&S::guards, &S::Guards::max_overlap>()},
      {.path = "guards.max_step_fraction",
       .default_yaml = "0.5",
       .unit = "radii per step",
       .real = above(0),
       .rule = "the run stops (or warns) when a disc moves farther than this fraction of its radius in one step",
       .access = field<&S::guards, &S::Guards::max_step_fraction>()},
      {.path = "guards.max_energy_residual",
       .default_yaml = "0.1",
       .unit = "of the energy in play",
       .real = above(0),
       .rule = "checked at every energy sample: |E(t) - E(0)| against the dissipated (by size) plus kinetic plus "
               "elastic energy; an unstable step creates energy (needs output.energy_interval > 0)",
       .access = field<&S::guards, &S::Guards::max_energy_residual>()},
      {.path = "guards.on_trip",
       .kind = ValueKind::choice,
       .default_yaml = "stop",
       .choices = choice_names<GuardAction>(),
       .rule = "stop: exit code 3 with the last good state in the file; warn: record and go on",
       .access = field<&S::guards, &S::Guards::on_trip>()},

      {.path = "seed", .kind = ValueKind::unsigned64, .default_yaml = "1", .access = field<&S::seed>()},
  };
  return table;
}

const KeyDescriptor* find_key(std::string_view path) {
  for (const auto& descriptor : schema()) {
    if (descriptor.path == path) return &descriptor;
  }
  return nullptr;
}

const KeyDescriptor& key_named(std::string_view path) {
  const KeyDescriptor* descriptor = find_key(path);
  if (descriptor == nullptr) throw std::logic_error("no schema key " + std::string(path));
  return *descriptor;
}

std::vector<std::string_view> section_names() {
  std::vector<std::string_view> sections;
  for (const auto& descriptor : schema()) {
    const auto section = section_of(descriptor.path);
    if (!section.empty() && std::find(sections.begin(), sections.end(), section) == sections.end()) {
      sections.push_back(section);
    }
  }
  return sections;
}

bool is_section(std::string_view name) {
  const auto sections = section_names();
  return std::find(sections.begin(), sections.end(), name) != sections.end();
}

std::vector<std::string_view> leaves_in_section(std::string_view section) {
  std::vector<std::string_view> leaves;
  for (const auto& descriptor : schema()) {
    if (section_of(descriptor.path) == section) leaves.push_back(leaf_of(descriptor.path));
  }
  return leaves;
}

std::vector<std::string_view> top_level_names() {
  std::vector<std::string_view> names = section_names();
  for (const auto leaf : leaves_in_section("")) names.push_back(leaf);
  return names;
}

// ---------------------------------------------------------------------------------------------
// Descriptions of valid values

std::string bound_text(std::string_view name, const RealRange& range) {
  const bool has_lo = std::isfinite(range.lo);
  const bool has_hi = std::isfinite(range.hi);
  const std::string lo_op = range.lo_inclusive ? " <= " : " < ";
  const std::string hi_op = range.hi_inclusive ? " <= " : " < ";
  const std::string lo_op_reversed = range.lo_inclusive ? " >= " : " > ";
  if (has_lo && has_hi)
    return format_exact(range.lo) + lo_op + std::string(name) + hi_op + format_exact(range.hi);
  if (has_lo) return std::string(name) + lo_op_reversed + format_exact(range.lo);
  if (has_hi) return std::string(name) + hi_op + format_exact(range.hi);
  return "any finite number";
}

std::string integer_bound_text(std::string_view name, const IntRange& range) {
  if (range.hi == std::numeric_limits<long>::max()) {
    return "integer " + std::string(name) + " >= " + std::to_string(range.lo);
  }
  return "integer " + std::to_string(range.lo) + " <= " + std::string(name) +
         " <= " + std::to_string(range.hi);
}

std::string range_text(const KeyDescriptor& key) {
  const auto name = leaf_of(key.path);
  switch (key.kind) {
    case ValueKind::real:
      return bound_text(name, key.real);
    case ValueKind::integer:
      return integer_bound_text(name, key.integer);
    case ValueKind::unsigned64:
      return "integer 0 <= " + std::string(name) +
             " <= " + std::to_string(std::numeric_limits<std::uint64_t>::max());
    case ValueKind::boolean:
      return "true or false (yes/no/on/off are not accepted)";
    case ValueKind::choice:
      return "one of " + join(key.choices, ", ");
    case ValueKind::text:
      return "a file path; a relative one is taken from the scene file's directory";
    case ValueKind::radius:
      return bound_text(name, key.real) + ", or a mapping {distribution: uniform, min, max} | {distribution: normal, "
             "mean, std, min, max} | {distribution: lognormal, median, sigma, min, max} | {distribution: bidisperse, "
             "small, large, large_fraction, fraction_of: number|volume}";
  }
  return {};
}

std::string with_rule(std::string text, const KeyDescriptor& key) {
  if (!key.rule.empty()) text += "; " + std::string(key.rule);
  return text;
}

// Valid values with unit and cross-key rule, for messages: "-90 < angle_deg < 90 (degrees)".
std::string valid_text(const KeyDescriptor& key) {
  std::string text = range_text(key);
  if (!key.unit.empty()) text += " (" + std::string(key.unit) + ")";
  return with_rule(text, key);
}

std::string_view kind_name(ValueKind kind) {
  switch (kind) {
    case ValueKind::real:
      return "number";
    case ValueKind::integer:
    case ValueKind::unsigned64:
      return "integer";
    case ValueKind::boolean:
      return "boolean";
    case ValueKind::choice:
      return "choice";
    case ValueKind::text:
      return "string";
    case ValueKind::radius:
      return "number|map";
  }
  return {};
}

std::string_view expected_text(ValueKind kind) {
  switch (kind) {
    case ValueKind::real:
      return "a number";
    case ValueKind::integer:
    case ValueKind::unsigned64:
      return "an integer";
    case ValueKind::boolean:
      return "a boolean";
    case ValueKind::choice:
      return "one of the choices";
    case ValueKind::text:
      return "a string";
    case ValueKind::radius:
      return "a number or a distribution mapping";
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Unknown keys

// The valid name closest to `unknown`, comparing full dotted paths and last components.
std::optional<std::string> nearest_key(std::string_view unknown) {
  std::vector<std::string_view> candidates = section_names();
  for (const auto& descriptor : schema()) candidates.push_back(descriptor.path);

  const auto unknown_leaf = leaf_of(unknown);
  const std::size_t tolerance = std::max<std::size_t>(1, unknown_leaf.size() / 3);
  const auto length_gap = [](std::string_view a, std::string_view b) {
    return a.size() > b.size() ? a.size() - b.size() : b.size() - a.size();
  };
  std::optional<std::string> best;
  std::size_t best_score = std::numeric_limits<std::size_t>::max();
  std::size_t best_full = best_score;
  for (const auto candidate : candidates) {
    // The distance is at least the difference in length: a candidate that cannot come within
    // the tolerance is skipped, so a megabyte-long key costs no O(length x candidate) table.
    if (std::min(length_gap(unknown, candidate), length_gap(unknown_leaf, leaf_of(candidate))) > tolerance) continue;
    const std::size_t full = edit_distance(unknown, candidate);
    const std::size_t score = std::min(full, edit_distance(unknown_leaf, leaf_of(candidate)));
    if (score < best_score || (score == best_score && full < best_full)) {
      best = std::string(candidate);
      best_score = score;
      best_full = full;
    }
  }
  if (best_score > tolerance) return std::nullopt;
  return best;
}

std::string valid_names_near(std::string_view unknown) {
  const auto section = section_of(unknown);
  if (!section.empty() && is_section(section)) {
    return "valid keys in " + std::string(section) + ": " + join(leaves_in_section(section), ", ");
  }
  return "valid top-level keys: " + join(top_level_names(), ", ");
}

// `prefix` names where the key was found ("scene.yaml:3" or "--set chute.x=1").
SceneError unknown_key_error(const std::string& path, const std::string& prefix, int line) {
  std::string message = prefix + ": unknown key '" + excerpt(path) + "'";
  if (const auto suggestion = nearest_key(path)) {
    message += "; did you mean '" + *suggestion + "'?";
  } else {
    message += "; " + valid_names_near(path);
  }
  return SceneError(path, line, message);
}

// ---------------------------------------------------------------------------------------------
// Reading YAML nodes

int line_of(const YAML::Mark& mark) { return mark.line >= 0 ? mark.line + 1 : 0; }

bool is_quoted(const YAML::Node& node) { return node.IsScalar() && node.Tag() == "!"; }

// The value as messages quote it (core/format.hpp's excerpt: escaped, at most 80 characters).
std::string written_text(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "(no value)";
  if (node.IsScalar()) return is_quoted(node) ? "\"" + excerpt(node.Scalar()) + "\"" : excerpt(node.Scalar());
  YAML::Emitter flow;
  flow << YAML::Flow << node;
  return excerpt(flow.c_str());
}

std::string_view shape_name(const YAML::Node& node) {
  if (node.IsNull()) return "no value";
  if (node.IsMap()) return "a mapping";
  if (node.IsSequence()) return "a sequence";
  return is_quoted(node) ? "a quoted string" : "a string";
}

[[noreturn]] void fail_value(const Entry& entry, const KeyDescriptor& key, const std::string& problem) {
  fail(entry, problem + "; valid: " + valid_text(key));
}

// The text of a plain (unquoted, untagged) scalar, as numbers and booleans must be written.
std::string plain_scalar(const Entry& entry, const KeyDescriptor& key) {
  const YAML::Node& node = entry.node;
  if (!node.IsScalar() || node.Tag() != "?") {
    fail_value(entry, key,
               "expected " + std::string(expected_text(key.kind)) + ", got " + std::string(shape_name(node)));
  }
  return node.Scalar();
}

std::string any_scalar(const Entry& entry, const KeyDescriptor& key) {
  if (!entry.node.IsScalar()) {
    fail_value(
        entry, key,
        "expected " + std::string(expected_text(key.kind)) + ", got " + std::string(shape_name(entry.node)));
  }
  return entry.node.Scalar();
}

Value read_real(const Entry& entry, const KeyDescriptor& key) {
  const auto number = parse_real(plain_scalar(entry, key));
  if (!number) fail_value(entry, key, "not a number");
  if (!std::isfinite(*number)) fail_value(entry, key, "not a finite number");
  if (*number != 0 && !std::isnormal(*number))
    fail_value(entry, key,
               "a subnormal number, too small to compute with (a nonzero number must be at least " +
                   format_exact(std::numeric_limits<double>::min()) + " in magnitude)");
  if (!key.real.contains(*number)) fail_value(entry, key, "out of range");
  return *number;
}

ParsedInteger read_integer_syntax(const Entry& entry, const KeyDescriptor& key) {
  const std::string text = plain_scalar(entry, key);
  const auto parsed = parse_integer(text);
  if (!parsed) fail_value(entry, key, parse_real(text) ? "not an integer" : "not a number");
  return *parsed;
}

Value read_integer(const Entry& entry, const KeyDescriptor& key) {
  const auto value = to_long(read_integer_syntax(entry, key));
  if (!value || *value < key.integer.lo || *value > key.integer.hi) fail_value(entry, key, "out of range");
  return *value;
}

Value read_unsigned64(const Entry& entry, const KeyDescriptor& key) {
  const ParsedInteger parsed = read_integer_syntax(entry, key);
  if (parsed.overflow || (parsed.negative && parsed.magnitude != 0)) fail_value(entry, key, "out of range");
  return parsed.magnitude;
}

Value read_boolean(const Entry& entry, const KeyDescriptor& key) {
  const std::string text = plain_scalar(entry, key);
  if (text == "true") return true;
  if (text == "false") return false;
  fail_value(entry, key, "not a boolean");
}

Value read_choice(const Entry& entry, const KeyDescriptor& key) {
  const std::string text = any_scalar(entry, key);
  if (std::find(key.choices.begin(), key.choices.end(), text) == key.choices.end()) {
    fail_value(entry, key, "not a valid choice");
  }
  return text;
}

Value read_text(const Entry& entry, const KeyDescriptor& key) {
  const std::string text = any_scalar(entry, key);
  if (text.empty()) fail_value(entry, key, "empty");
  // A path is handed to C APIs, which would stop at the NUL and open a different file.
  if (text.find('\0') != std::string::npos) fail_value(entry, key, "contains a NUL character");
  return text;
}

// ---------------------------------------------------------------------------------------------
// particles.radius as a distribution: a mapping of sub-keys, each checked like a key of its own
// (with its line), the sub-keys of one distribution only.

struct RadiusSubKey {
  std::string_view name;
  RealRange range;
  std::string_view unit;
  double RadiusDistribution::*field;
};

constexpr std::array<RadiusSubKey, 9> kRadiusSubKeys{{
    {"min", above(0), "m", &RadiusDistribution::min},
    {"max", above(0), "m", &RadiusDistribution::max},
    {"mean", above(0), "m", &RadiusDistribution::mean},
    {"std", above(0), "m", &RadiusDistribution::std},
    {"median", above(0), "m", &RadiusDistribution::median},
    {"sigma", above(0), "std of ln r", &RadiusDistribution::sigma},
    {"small", above(0), "m", &RadiusDistribution::small},
    {"large", above(0), "m", &RadiusDistribution::large},
    {"large_fraction", open_interval(0, 1), "of fraction_of", &RadiusDistribution::large_fraction},
}};

// The sub-keys each distribution takes besides `distribution` (all required but fraction_of).
std::vector<std::string_view> radius_sub_keys(RadiusLaw law) {
  switch (law) {
    case RadiusLaw::uniform:
      return {"min", "max"};
    case RadiusLaw::normal:
      return {"mean", "std", "min", "max"};
    case RadiusLaw::lognormal:
      return {"median", "sigma", "min", "max"};
    case RadiusLaw::bidisperse:
      return {"small", "large", "large_fraction", "fraction_of"};
    case RadiusLaw::single:
      break;
  }
  return {};
}

std::vector<std::string_view> radius_law_choices() {
  std::vector<std::string_view> names = choice_names<RadiusLaw>();
  names.erase(names.begin());  // `single` is written as a plain number
  return names;
}

// The truncation must keep enough of the normal or lognormal for the rejection sampler
// (setup/radii.cpp) to draw about 1 / kept_fraction times per disc: 1 % bounds that to 100.
constexpr double kMinKeptFraction = 0.01;

Value read_radius_distribution(const Entry& entry, const KeyDescriptor& key) {
  const std::string prefix = entry.key + ".";
  std::map<std::string, Entry, std::less<>> subs;
  for (const auto& pair : entry.node) {
    const int line = entry.origin == Origin::file ? line_of(pair.first.Mark()) : entry.line;
    const std::string where = entry.origin == Origin::file ? at_line(entry.source, line) : "--set " + entry.key;
    if (!pair.first.IsScalar())
      throw SceneError(entry.key, line, where + ": a key of " + entry.key + " is " +
                                            std::string(shape_name(pair.first)) + "; keys must be plain names");
    const std::string path = prefix + pair.first.Scalar();
    Entry sub{path, pair.second, written_text(pair.second), entry.origin, line, entry.source};
    if (const auto it = subs.find(path); it != subs.end())
      throw SceneError(path, line, where + ": duplicate key '" + excerpt(path) + "' (first given at " +
                                       it->second.location() + ")");
    subs.emplace(path, std::move(sub));
  }
  const auto sub = [&](std::string_view name) -> const Entry* {
    const auto it = subs.find(prefix + std::string(name));
    return it == subs.end() ? nullptr : &it->second;
  };
  const KeyDescriptor law_key{.path = "particles.radius.distribution",
                              .kind = ValueKind::choice,
                              .choices = radius_law_choices()};
  const Entry* law_entry = sub("distribution");
  if (law_entry == nullptr)
    fail(entry, "a radius distribution names its law: missing key 'distribution'; valid: " + valid_text(key));
  RadiusDistribution d;
  d.law = value_named<RadiusLaw>(std::get<std::string>(read_choice(*law_entry, law_key)));
  const std::vector<std::string_view> names = radius_sub_keys(d.law);
  const std::string valid_keys = "valid keys of distribution " + to_string(d.law) + ": distribution, " + join(names, ", ");
  for (const auto& [path, given] : subs) {
    const auto name = std::string_view(path).substr(prefix.size());
    if (name == "distribution" || std::find(names.begin(), names.end(), name) != names.end()) continue;
    const std::string where = given.origin == Origin::file ? at_line(given.source, given.line) : "--set " + entry.key;
    throw SceneError(path, given.line, where + ": unknown key '" + excerpt(path) + "' for distribution " +
                                           to_string(d.law) + "; " + valid_keys);
  }
  for (const RadiusSubKey& field : kRadiusSubKeys) {
    if (std::find(names.begin(), names.end(), field.name) == names.end()) continue;
    const Entry* given = sub(field.name);
    const std::string path = prefix + std::string(field.name);
    if (given == nullptr)
      throw SceneError(path, entry.line, entry.where() + ": missing key '" + path + "', required by distribution " +
                                             to_string(d.law) + "; " + valid_keys);
    const KeyDescriptor field_key{.path = given->key, .unit = field.unit, .real = field.range};
    d.*field.field = std::get<double>(read_real(*given, field_key));
  }
  if (d.law == RadiusLaw::bidisperse) {
    if (const Entry* basis = sub("fraction_of")) {
      const KeyDescriptor basis_key{.path = basis->key, .kind = ValueKind::choice,
                                    .choices = choice_names<FractionBasis>(),
                                    .rule = "what large_fraction counts: discs, or their area (2D volume)"};
      d.fraction_basis = value_named<FractionBasis>(std::get<std::string>(read_choice(*basis, basis_key)));
    }
    if (!(d.large > d.small))
      fail(*sub("large"), "not larger than small = " + format_exact(d.small) + " (" + sub("small")->location() +
                              "); valid: large > small (m)");
    return d;
  }
  if (!(d.max > d.min))
    fail(*sub("max"), "not larger than min = " + format_exact(d.min) + " (" + sub("min")->location() +
                          "); valid: max > min (m)");
  if (d.law == RadiusLaw::normal || d.law == RadiusLaw::lognormal) {
    const double kept = kept_fraction(d);
    if (!(kept >= kMinKeptFraction))
      fail(entry, "[min, max] = [" + format_exact(d.min) + ", " + format_exact(d.max) + "] m holds only " +
                      format_brief(kept) + " of the untruncated " + to_string(d.law) +
                      " distribution; valid: bounds that hold at least 0.01 of it (the draws are by rejection)");
  }
  return d;
}

Value read_value(const Entry& entry, const KeyDescriptor& key) {
  switch (key.kind) {
    case ValueKind::real:
      return read_real(entry, key);
    case ValueKind::integer:
      return read_integer(entry, key);
    case ValueKind::unsigned64:
      return read_unsigned64(entry, key);
    case ValueKind::boolean:
      return read_boolean(entry, key);
    case ValueKind::choice:
      return read_choice(entry, key);
    case ValueKind::text:
      return read_text(entry, key);
    case ValueKind::radius:
      if (entry.node.IsMap()) return read_radius_distribution(entry, key);
      return read_real(entry, key);
  }
  throw std::logic_error("unhandled value kind");
}

// ---------------------------------------------------------------------------------------------
// Input checks before parsing

void check_size(std::string_view text, const std::string& source) {
  if (text.size() > kMaxSceneBytes) {
    throw SceneError("", 0, source + ": larger than 1 MiB; scene files are at most 1 MiB");
  }
}

// yaml-cpp ends a comment at a NUL and the stored verbatim scene would be cut there (C strings):
// a scene is text, and no NUL has a meaning in it.
void check_no_nul(std::string_view text, const std::string& source) {
  const auto offset = text.find('\0');
  if (offset == std::string_view::npos) return;
  const int line = line_at_offset(text, offset);
  const auto line_start = text.rfind('\n', offset);
  const std::size_t column = offset - (line_start == std::string_view::npos ? 0 : line_start + 1) + 1;
  throw SceneError("", line,
                   at_line(source, line) + ": a NUL byte (column " + std::to_string(column) +
                       "); scene files are text and hold no NUL bytes");
}

void check_utf8(std::string_view text, const std::string& source) {
  if (const auto offset = first_invalid_utf8(text)) {
    const int line = line_at_offset(text, *offset);
    throw SceneError("", line,
                     at_line(source, line) + ": byte " + hex_byte(static_cast<unsigned char>(text[*offset])) +
                         " is not valid UTF-8; scene files must be UTF-8 text");
  }
}

// Records where the last YAML document started and where its first node is.
class DocumentStarts final : public YAML::EventHandler {
 public:
  YAML::Mark start;                      // the document (its "---" when there is one)
  std::optional<YAML::Mark> first_node;  // its top-level node, unless that is empty
  void OnDocumentStart(const YAML::Mark& mark) override {
    start = mark;
    first_node.reset();
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}  // an empty document: its start is clearer
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { node_at(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t, const std::string&) override {
    node_at(mark);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    node_at(mark);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    node_at(mark);
  }
  void OnMapEnd() override {}

 private:
  void node_at(const YAML::Mark& mark) {
    if (!first_node) first_node = mark;
  }
};

// The first document's tree and where a second document starts (nullopt when there is none).
// Not YAML::LoadAll: in yaml-cpp 0.7 a token that cannot start a node at the top level (a
// stray ',' as in the text ",") is never consumed, so LoadAll appends empty documents forever
// and eats all memory (yaml-cpp issue #1040, fixed upstream after 0.8 by PR #1319). Here the
// parser is driven directly and a document that starts where the previous one started (no
// token consumed) is reported as malformed YAML at that character.
std::pair<YAML::Node, std::optional<YAML::Mark>> load_documents(const std::string& text) {
  std::istringstream stream(text);
  YAML::Parser parser(stream);
  DocumentStarts starts;
  std::vector<YAML::Mark> marks;
  std::optional<YAML::Mark> second;  // the second document's first node
  while (marks.size() < 3 && parser.HandleNextDocument(starts)) {
    if (!marks.empty() && starts.start.pos == marks.back().pos) {
      const auto offset = static_cast<std::size_t>(std::max(starts.start.pos, 0));
      const std::string what = offset < text.size() ? "'" + text.substr(offset, 1) + "'" : "end of input";
      throw YAML::ParserException(starts.start, "unexpected " + what + " where a node should start");
    }
    marks.push_back(starts.start);
    if (marks.size() == 2) second = starts.first_node.value_or(starts.start);
  }
  return {YAML::Load(text), second};
}

YAML::Node parse_document(const std::string& text, const std::string& source) {
  YAML::Node first;
  std::optional<YAML::Mark> second;
  try {
    std::tie(first, second) = load_documents(text);
  } catch (const YAML::Exception& error) {
    const int line = line_of(error.mark);
    throw SceneError(
        "", line,
        at_line(source, line) + ": malformed YAML: " + error.msg +
            (error.mark.column >= 0 ? " (column " + std::to_string(error.mark.column + 1) + ")" : ""));
  }
  if (!first.IsDefined() || first.IsNull()) {
    throw SceneError("", 0,
                     source + ": the scene is empty; expected a mapping of sections (" +
                         join(top_level_names(), ", ") + ")");
  }
  if (second) {
    const int line = line_of(*second);
    throw SceneError("", line,
                     at_line(source, line) + ": a second YAML document; a scene file holds exactly one");
  }
  const YAML::Node root = first;
  if (!root.IsMap()) {
    const int line = line_of(root.Mark());
    throw SceneError("", line,
                     at_line(source, line) + ": the top level must be a mapping of sections (" +
                         join(top_level_names(), ", ") + "), got " + std::string(shape_name(root)));
  }
  return root;
}

// ---------------------------------------------------------------------------------------------
// From the YAML tree to entries (structure: known keys, no duplicates, sections are mappings)

class DuplicateGuard {
 public:
  void check(const std::string& path, int line, const std::string& source) {
    const auto [it, inserted] = first_line_.emplace(path, line);
    if (!inserted) {
      throw SceneError(path, line,
                       at_line(source, line) + ": duplicate key '" + excerpt(path) + "' (first given at line " +
                           std::to_string(it->second) + ")");
    }
  }

 private:
  std::map<std::string, int> first_line_;
};

std::string key_name(const YAML::Node& key, const std::string& section, const std::string& source) {
  const int line = line_of(key.Mark());
  if (!key.IsScalar() && !key.IsNull()) {
    const std::string where = section.empty() ? "the top level" : "section '" + section + "'";
    throw SceneError(section, line,
                     at_line(source, line) + ": a key in " + where + " is " + std::string(shape_name(key)) +
                         "; keys must be plain names");
  }
  const std::string name = key.IsNull() ? std::string{} : key.Scalar();
  return section.empty() ? name : section + "." + name;
}

void add_file_entry(const std::string& path, const YAML::Node& value, int line, const LoadContext& context,
                    Resolution& resolution) {
  resolution.entries[path] = Entry{path, value, written_text(value), Origin::file, line, context.source};
}

void collect_section(const std::string& section, const YAML::Node& body, int line, const LoadContext& context,
                     Resolution& resolution) {
  if (!body.IsMap()) {
    throw SceneError(section, line,
                     at_line(context.source, line) + ": " + section + " = " + written_text(body) +
                         ": a section must be a mapping of keys (" + join(leaves_in_section(section), ", ") +
                         ")");
  }
  DuplicateGuard guard;
  for (const auto& pair : body) {
    const std::string path = key_name(pair.first, section, context.source);
    const int key_line = line_of(pair.first.Mark());
    guard.check(path, key_line, context.source);
    if (find_key(path) == nullptr) throw unknown_key_error(path, at_line(context.source, key_line), key_line);
    add_file_entry(path, pair.second, key_line, context, resolution);
  }
}

void collect_entries(const YAML::Node& root, const LoadContext& context, Resolution& resolution) {
  DuplicateGuard guard;
  for (const auto& pair : root) {
    const std::string name = key_name(pair.first, "", context.source);
    const int line = line_of(pair.first.Mark());
    guard.check(name, line, context.source);
    if (is_section(name)) {
      collect_section(name, pair.second, line, context, resolution);
    } else if (find_key(name) != nullptr) {
      add_file_entry(name, pair.second, line, context, resolution);
    } else {
      throw unknown_key_error(name, at_line(context.source, line), line);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// --set overrides

// steps and end_time exclude each other, and so do an output's two cadences: an override of one
// replaces the other from the file.
std::string exclusive_partner(std::string_view path) {
  if (path == "integration.steps") return "integration.end_time";
  if (path == "integration.end_time") return "integration.steps";
  for (const CadencePair& c : kCadences) {
    if (path == c.interval) return std::string(c.every);
    if (path == c.every) return std::string(c.interval);
  }
  return "";
}

void drop_file_partner(const std::string& path, Resolution& resolution) {
  const std::string partner = exclusive_partner(path);
  const Entry* entry = resolution.find(partner);
  if (entry != nullptr && entry->origin == Origin::file) resolution.entries.erase(partner);
}

void apply_override(const std::string& argument, Resolution& resolution) {
  const std::string prefix = "--set " + excerpt(argument);
  if (const auto offset = first_invalid_utf8(argument)) {
    throw SceneError(
        "", 0,
        prefix + ": byte " + hex_byte(static_cast<unsigned char>(argument[*offset])) + " is not valid UTF-8");
  }
  const auto equals = argument.find('=');
  const std::string path = trim(std::string_view(argument).substr(0, equals));
  if (equals == std::string::npos || path.empty()) {
    throw SceneError("", 0, prefix + ": expected dotted.key=value, e.g. --set chute.angle_deg=25");
  }
  if (find_key(path) == nullptr) {
    if (is_section(path)) {
      throw SceneError(path, 0,
                       prefix + ": '" + excerpt(path) + "' is a section; set one of its keys (" +
                           join(leaves_in_section(path), ", ") + ")");
    }
    throw unknown_key_error(path, prefix, 0);
  }
  const std::string text = argument.substr(equals + 1);
  YAML::Node value;
  std::optional<YAML::Mark> second_document;
  try {
    std::tie(value, second_document) = load_documents(text);
  } catch (const YAML::Exception& error) {
    throw SceneError(
        path, 0, prefix + ": not a YAML value (" + error.msg + "); valid: " + valid_text(key_named(path)));
  }
  if (second_document) {
    throw SceneError(path, 0,
                     prefix + ": not a YAML value (a second document); valid: " + valid_text(key_named(path)));
  }
  drop_file_partner(path, resolution);
  resolution.entries[path] = Entry{path, value, excerpt(text), Origin::override_arg, 0, "--set"};
}

// ---------------------------------------------------------------------------------------------
// Per-key validation against the table

const Entry& insert_default(const KeyDescriptor& key, const std::string& source, Resolution& resolution) {
  const std::string path(key.path);
  Entry entry{path,
              YAML::Load(std::string(key.default_yaml)),
              std::string(key.default_yaml),
              Origin::default_value,
              0,
              source};
  return resolution.entries[path] = std::move(entry);
}

void resolve_keys(const std::string& source, Resolution& resolution) {
  for (const auto& key : schema()) {
    const Entry* entry = resolution.find(key.path);
    if (entry == nullptr) {
      if (key.presence == Presence::required) {
        throw SceneError(
            std::string(key.path), 0,
            source + ": missing required key '" + std::string(key.path) + "'; valid: " + valid_text(key));
      }
      if (key.presence == Presence::conditional) continue;
      entry = &insert_default(key, source, resolution);
    }
    key.access.apply(resolution, read_value(*entry, key));
  }
}

// ---------------------------------------------------------------------------------------------
// Cross-key rules

void check_rough_bed_fit(const Resolution& r) {
  if (r.scene.bed.type != BedType::rough || r.scene.bed.radius_ratio < 0.8) return;
  fail(r.at("bed.radius_ratio"), "too large for bed.type rough (" + r.at("bed.type").location() +
                                     "); valid: " + std::string(kRoughBedRule));
}

// Largest over smallest radius: 1 for discs of one size. The lattice rules below hold for the
// largest disc, in units of R (the smallest).
double size_ratio(const Scene& s) {
  const RadiusDistribution& d = s.particles.distribution;
  return d.is_single() ? 1.0 : d.largest() / d.smallest();
}

// A distribution is drawn onto the lattice; a start file gives each disc's radius itself.
// With one, the chute must be long enough for its largest disc (the periodic neighbour search
// needs L >= 4 r_max, and a disc touches another through one periodic image at most), and the
// lattice pitch must hold two of them.
void check_radius_distribution(const Resolution& r) {
  const Scene& s = r.scene;
  if (s.particles.distribution.is_single()) return;
  const Entry& radius = r.at("particles.radius");
  if (s.initial.kind != InitialKind::lattice)
    fail(radius, "a radius distribution needs the lattice start (initial.kind = file, " +
                     r.at("initial.kind").location() +
                     "); valid: a number, with a start file, whose radius column gives each disc's radius");
  const double ratio = size_ratio(s);
  const std::string largest = "particles.radius (" + radius.location() + ") draws radii up to " +
                              format_brief(s.particles.distribution.largest()) + " m = " + format_brief(ratio) +
                              " R (R = " + format_brief(s.particles.radius) + " m, its smallest radius)";
  if (s.chute.length_R < 4.0 * ratio)
    fail(r.at("chute.length_R"), "too short for the largest disc: " + largest + "; valid: length_R >= 4 * " +
                                     format_brief(ratio) + " = " + format_brief(4.0 * ratio) +
                                     " (units of R), since the periodic neighbour search needs L >= 4 r_max");
  if (!(s.initial.spacing_R > 2.0 * ratio))
    fail(r.at("initial.spacing_R"), "too small for the largest disc: " + largest + "; valid: spacing_R > 2 * " +
                                        format_brief(ratio) + " = " + format_brief(2.0 * ratio) +
                                        " (units of R), so that neighbouring lattice discs cannot start overlapping");
}

void check_lattice_disturbance(const Resolution& r) {
  const auto& initial = r.scene.initial;
  const double ratio = size_ratio(r.scene);
  const double limit = (initial.spacing_R - 2.0 * ratio) / 2.0;
  if (initial.disturbance_R < limit) return;
  if (ratio != 1.0)
    fail(r.at("initial.disturbance_R"),
         "too large for spacing_R = " + format_brief(initial.spacing_R) + " (" + r.at("initial.spacing_R").location() +
             ") and the largest disc of " + format_brief(ratio) + " R (particles.radius); valid: 0 <= disturbance_R < "
             "(spacing_R - 2 * " + format_brief(ratio) + ")/2 = " + format_brief(limit) +
             " (units of R), so that neighbouring lattice discs cannot start overlapping");
  fail(r.at("initial.disturbance_R"),
       "too large for spacing_R = " + format_brief(initial.spacing_R) + " (" +
           r.at("initial.spacing_R").location() +
           "); valid: 0 <= disturbance_R < (spacing_R - 2)/2 = " + format_brief(limit) +
           " (units of R), so that neighbouring lattice discs cannot start overlapping");
}

void check_lattice_clears_bed(const Resolution& r) {
  const Scene& s = r.scene;
  if (s.initial.kind != InitialKind::lattice || s.bed.type == BedType::none) return;
  const double lowest_reach = s.initial.first_row_height_R - s.initial.disturbance_R;
  const double bed_top = size_ratio(s) + s.bed.radius_ratio;
  if (lowest_reach > bed_top) return;
  if (!s.particles.distribution.is_single())
    fail(r.at("initial.first_row_height_R"),
         "the largest disc of the lowest lattice row can touch the bed: first_row_height_R - disturbance_R = " +
             format_brief(lowest_reach) + " is not > r_max/R + radius_ratio = " + format_brief(bed_top) +
             "; valid: first_row_height_R > " + format_brief(s.initial.disturbance_R + bed_top) +
             " (units of R) with disturbance_R = " + format_brief(s.initial.disturbance_R) + ", r_max = " +
             format_brief(size_ratio(s)) + " R (particles.radius) and bed.radius_ratio = " +
             format_brief(s.bed.radius_ratio) + ", so that the lowest row starts clear of the bed discs/wall");
  fail(r.at("initial.first_row_height_R"),
       "the lowest lattice row can touch the bed: first_row_height_R - disturbance_R = " +
           format_brief(lowest_reach) + " is not > 1 + radius_ratio = " + format_brief(bed_top) +
           "; valid: first_row_height_R > " + format_brief(s.initial.disturbance_R + bed_top) +
           " (units of R) with disturbance_R = " + format_brief(s.initial.disturbance_R) +
           " and bed.radius_ratio = " + format_brief(s.bed.radius_ratio) +
           ", so that the lowest row starts clear of the bed discs/wall");
}

void resolve_initial_file(const LoadContext& context, Resolution& r) {
  const Entry* file = r.find("initial.file");
  const Entry& kind = r.at("initial.kind");
  if (r.scene.initial.kind == InitialKind::lattice) {
    if (file != nullptr) {
      fail(*file, "not allowed with initial.kind lattice (" + kind.location() +
                      "); give initial.kind file to start from a file");
    }
    return;
  }
  if (file == nullptr) {
    throw SceneError("initial.file", 0,
                     context.source + ": missing key 'initial.file', required by initial.kind file (" +
                         kind.location() + "); valid: " + valid_text(key_named("initial.file")));
  }
  const std::filesystem::path base =
      file->origin == Origin::override_arg ? std::filesystem::current_path() : context.relative_base;
  r.scene.initial.file = (base / std::filesystem::path(r.scene.initial.file)).lexically_normal().string();
}

void resolve_step_count(const std::string& source, Resolution& r) {
  const Entry* steps = r.find("integration.steps");
  const Entry* end_time = r.find("integration.end_time");
  if (steps != nullptr && end_time != nullptr) {
    fail(*end_time,
         "integration.steps is also given (" + steps->location() + "); " + std::string(kStepsRule));
  }
  if (steps == nullptr && end_time == nullptr) {
    throw SceneError("integration.steps", 0,
                     source + ": missing required key: " + std::string(kStepsRule) +
                         " (steps: integer >= 0; end_time: s, >= 0)");
  }
  if (end_time != nullptr) {
    const double ratio = *r.end_time / r.scene.integration.dt;
    if (!(ratio < static_cast<double>(std::numeric_limits<long>::max()))) {
      fail(*end_time, "end_time / dt = " + format_brief(ratio) +
                          " steps is more than a run can count; valid: "
                          "end_time / dt < 9.2e18");
    }
    r.scene.integration.steps = static_cast<long>(std::llround(ratio));
  }
  // Every output is stamped with step * dt: that time must be a number.
  const double simulated = static_cast<double>(r.scene.integration.steps) * r.scene.integration.dt;
  if (!std::isfinite(simulated)) {
    fail(end_time != nullptr ? *end_time : *steps,
         "steps * dt = " + format_brief(simulated) + " s is not a finite time (dt = " +
             format_brief(r.scene.integration.dt) + " s); valid: steps * dt < 1.8e308 s");
  }
}

void check_observables(const Resolution& r) {
  const Scene& s = r.scene;
  const double bins = s.profiles.height_R / s.profiles.bin_width_R;
  if (bins > 100000)
    fail(r.at("profiles.bin_width_R"), "gives " + format_brief(bins) + " bins for profiles.height_R = " +
                                            format_brief(s.profiles.height_R) +
                                            "; valid: height_R / bin_width_R <= 100000");
  const double cg_bins = s.coarse_grain.height_R / s.coarse_grain.bin_width_R;
  if (cg_bins > 100000)
    fail(r.at("coarse_grain.bin_width_R"), "gives " + format_brief(cg_bins) + " bins for coarse_grain.height_R = " +
                                                format_brief(s.coarse_grain.height_R) +
                                                "; valid: height_R / bin_width_R <= 100000");
  if (s.coarse_grain.kernel == CgKernel::heaviside)
    if (const Entry* width = r.find("coarse_grain.width_R"); width != nullptr && width->origin != Origin::default_value)
      fail(*width, "is not used by the heaviside kernel (its bins are its width); valid: leave it out, or "
                   "coarse_grain.kernel: gaussian or lucy");
  if (s.coarse_grain.steady_tolerance > 0 && s.coarse_grain.interval == 0)
    fail(r.at("coarse_grain.steady_tolerance"), "needs the coarse-grained fields; valid: coarse_grain.interval > 0");
  const long check = s.clusters.check_interval;
  if (s.clusters.interval > 0 && s.clusters.interval % check != 0)
    fail(r.at("clusters.interval"), "is not a multiple of clusters.check_interval = " + std::to_string(check) +
                                         "; valid: a multiple of check_interval, so each frame is labelled from a "
                                         "check made at that step");
  if (s.clusters.interval > 0 && s.profiles.interval > 0 && s.profiles.interval % check != 0)
    fail(r.at("profiles.interval"), "is not a multiple of clusters.check_interval = " + std::to_string(check) +
                                         " while clusters are tracked; valid: a multiple of check_interval, so the "
                                         "cluster density uses a check made at the profile's step");
  const bool needs_energy = s.regime.detect_kink || s.regime.steady_tolerance > 0;
  if (needs_energy && s.output.energy_interval == 0)
    fail(r.at(s.regime.detect_kink ? "regime.detect_kink" : "regime.steady_tolerance"),
         "needs the energy series; valid: output.energy_interval > 0");
  if (s.regime.stop_at_steady && s.regime.steady_tolerance == 0)
    fail(r.at("regime.stop_at_steady"), "needs steady-state detection; valid: regime.steady_tolerance > 0");
}

// Rotation exists exactly when friction does: without a tangential force nothing could spin a
// disc, and a frictional disc that cannot turn is not the paper's model.
void resolve_effects(Resolution& r) {
  Scene::Effects& e = r.scene.effects;
  const bool frictional = e.friction != FrictionLaw::none;
  if (const Entry* rotation = r.find("effects.rotation"); rotation == nullptr) {
    e.rotation = frictional;
  } else if (e.rotation && !frictional) {
    fail(*rotation, "needs friction: nothing could spin a disc without a tangential force (effects.friction = none, " +
                        r.at("effects.friction").location() + "); valid: false, or effects.friction: haff_werner");
  } else if (!e.rotation && frictional) {
    fail(*rotation, "frictional discs must rotate (effects.friction = " + to_string(e.friction) + ", " +
                        r.at("effects.friction").location() + "); valid: true, or leave it out");
  }
  if (const Entry& phase = r.at("effects.normal_damping_while");
      e.damping_phase != DampingPhase::always && !e.normal_damping)
    fail(phase, "has no damping to restrict: effects.normal_damping is false (" + r.at("effects.normal_damping").location() +
                    "); valid: always, or effects.normal_damping: true");
  // A reading other than the default of a tangential law the scene does not have is an error
  // (the defaults themselves come back in every resolved scene).
  for (const auto& [key, read] : {std::pair{"effects.slip_velocity", e.slip != SlipReading::physical},
                                  std::pair{"effects.coulomb_cap", e.coulomb_cap != CoulombCap::total_normal_force},
                                  std::pair{"effects.lever_arm", e.lever_arm != LeverArm::contact_point}})
    if (read && !frictional)
      fail(r.at(key), "reads the tangential law, which this scene does not have (effects.friction = none, " +
                          r.at("effects.friction").location() + "); valid: leave it out, or effects.friction: haff_werner");
  if (const Entry& slip = r.at("effects.slip_velocity"); e.slip == SlipReading::as_printed) {
    if (!r.scene.particles.distribution.is_single())
      fail(slip, "as_printed is eq. 6 with one radius R for every disc (particles.radius is a distribution, " +
                     r.at("particles.radius").location() + "); valid: physical");
    if (e.friction == FrictionLaw::cundall_strack)
      fail(slip, "as_printed is eq. 6, read with eq. 5's viscous friction (effects.friction = cundall_strack, " +
                     r.at("effects.friction").location() + "); valid: physical, or effects.friction: haff_werner");
  }
  if (!r.scene.bed.friction) {
    const Entry& bed_friction = r.at("bed.friction");
    if (e.friction != FrictionLaw::haff_werner)
      fail(bed_friction, "a frictionless bed is defined for effects.friction haff_werner (effects.friction = " +
                             to_string(e.friction) + ", " + r.at("effects.friction").location() + "); valid: true");
    if (e.rolling != RollingLaw::none)
      fail(bed_friction, "a frictionless bed is defined without rolling resistance (effects.rolling_resistance = " +
                             to_string(e.rolling) + "); valid: true, or effects.rolling_resistance: none");
    if (r.scene.bed.type == BedType::none)
      fail(bed_friction, "a frictionless bed needs a bed (bed.type none); valid: leave it out");
  }
  if (e.clamp_normal_force && !e.normal_damping)
    fail(r.at("effects.clamp_normal_force"),
         "has nothing to clamp: without effects.normal_damping the Hertz force is never attractive; valid: false, or "
         "effects.normal_damping: true");
  // The parameters of a tangential or rolling law the scene does not use are errors, not ignored.
  const bool spring = e.friction == FrictionLaw::cundall_strack;
  if (const Entry* k_T = r.find("contact.k_T"); k_T != nullptr && !spring)
    fail(*k_T, "belongs to the tangential spring; valid: only with effects.friction: cundall_strack (" +
                   r.at("effects.friction").location() + ")");
  if (const Entry* gamma_T = r.find("contact.gamma_T"); gamma_T != nullptr && !spring)
    fail(*gamma_T, "belongs to the tangential spring; valid: only with effects.friction: cundall_strack (" +
                       r.at("effects.friction").location() + ")");
  if (spring) {
    if (r.find("contact.k_T") == nullptr)
      fail(r.at("effects.friction"), "needs the spring's stiffness; valid: give contact.k_T > 0 (N/m)");
    if (const Entry& gamma_S = r.at("contact.gamma_S"); gamma_S.origin != Origin::default_value)
      fail(gamma_S, "belongs to haff_werner friction; with effects.friction: cundall_strack the tangential "
                    "damping is contact.gamma_T");
  }
  const Entry& rolling = r.at("effects.rolling_resistance");
  if (e.rolling != RollingLaw::none && !frictional)
    fail(rolling, "needs rotating discs; valid: none, or effects.friction haff_werner or cundall_strack");
  for (const auto& [key, law] : {std::pair{"contact.mu_R", RollingLaw::constant_torque},
                                 std::pair{"contact.eta_R", RollingLaw::viscous}}) {
    const Entry* entry = r.find(key);
    if (entry != nullptr && e.rolling != law)
      fail(*entry, "belongs to effects.rolling_resistance: " + to_string(law) + " (" + rolling.location() + ")");
    if (entry == nullptr && e.rolling == law)
      fail(rolling, std::string("needs its coefficient; valid: give ") + key +
                        (law == RollingLaw::viscous ? " >= 0 (N m s)" : " >= 0"));
  }
  const Entry& integrator = r.at("integration.integrator");
  if (r.scene.integration.integrator == IntegratorKind::verlet_exact_damping &&
      r.scene.integration.contact_onset == ContactOnset::resolved)
    fail(r.at("integration.contact_onset"),
         "resolved is for the integrators that sample the forces (the split method relaxes the damping of the "
         "contacts it finds at each step, " + integrator.location() + "); valid: sampled, or integration.integrator: "
         "velocity-verlet, gear-3/16 or gear-3/20");
  if (r.scene.integration.integrator == IntegratorKind::verlet_exact_damping && (spring || e.rolling != RollingLaw::none))
    fail(integrator, "relaxes only the paper's viscous friction; with effects.friction cundall_strack or "
                     "effects.rolling_resistance use velocity-verlet, gear-3/16 or gear-3/20");
}

// contact.restitution, contact.contact_time and contact.impact_speed: the physical form of the
// normal law's constants, resolved into k_N and gamma_N (alpha for hertz_tsuji) for a head-on
// collision of two flow discs, M_eff = M/2 (core/normal_collision.hpp has the scaling).
void resolve_contact_constants(Resolution& r) {
  Scene::Contact& c = r.scene.contact;
  const Scene::Effects& e = r.scene.effects;
  const NormalFamily family = normal_family_of(r.scene);
  const Entry& law = r.at("contact.normal_law");
  const Entry* restitution = r.find("contact.restitution");
  const Entry* contact_time = r.find("contact.contact_time");
  const Entry* impact_speed = r.find("contact.impact_speed");
  const Entry& k_N = r.at("contact.k_N");
  const Entry& gamma_N = r.at("contact.gamma_N");
  const bool k_given = k_N.origin != Origin::default_value, gamma_given = gamma_N.origin != Origin::default_value;
  const bool hertz_like = family != NormalFamily::linear;
  if (family == NormalFamily::hertz_tsuji && gamma_given)
    fail(gamma_N, "is not used by hertz_tsuji (" + law.location() +
                      "): its damping follows from contact.restitution; valid: leave gamma_N out");
  if (family == NormalFamily::hertz_tsuji && restitution == nullptr)
    fail(law, "needs the restitution its damping gives; valid: give contact.restitution in (0, 1]");
  if (contact_time != nullptr && restitution == nullptr)
    fail(*contact_time, "needs contact.restitution as well (the damping changes the contact time); valid: give "
                        "both, or k_N and gamma_N");
  if (contact_time != nullptr && k_given)
    fail(k_N, "is also given as contact.contact_time (" + contact_time->location() + "); valid: one of them");
  if (!hertz_like && impact_speed != nullptr)
    fail(*impact_speed, "has no meaning for the linear law: its restitution and contact time are the same at every "
                        "speed; valid: leave it out");
  if (restitution == nullptr) {
    if (impact_speed != nullptr)
      fail(*impact_speed, "needs contact.restitution: it says at which speed restitution and contact_time hold");
    if (!k_given && family == NormalFamily::linear)
      fail(law, "needs its stiffness; valid: contact.k_N > 0 (N/m), or contact.restitution with "
                "contact.contact_time");
    return;
  }
  if (gamma_given)
    fail(gamma_N, "is also given as contact.restitution (" + restitution->location() + "); valid: one of them");
  if (!e.normal_damping && c.restitution < 1)
    fail(*restitution, "needs the damping term that dissipates; valid: 1, or effects.normal_damping: true");
  const bool speed_matters = family == NormalFamily::hertz || (hertz_like && contact_time != nullptr);
  if (speed_matters && impact_speed == nullptr)
    fail(*restitution, std::string(family == NormalFamily::hertz
                                       ? "the restitution of a Hertz contact damped by gamma_N M_eff dxi/dt depends on "
                                         "the impact speed"
                                       : "the contact time of a Hertz contact depends on the impact speed") +
                           "; valid: give contact.impact_speed > 0 (m/s) at which it holds");
  if (!k_given && !contact_time && family != NormalFamily::hertz)
    fail(law, "needs its stiffness; valid: contact.k_N > 0, or contact.contact_time");
  const double m_pair = 0.5 * r.scene.particles.mass;
  const double speed = impact_speed != nullptr ? c.impact_speed : 1.0;
  const double opening_share = e.damping_phase == DampingPhase::closing ? 0.0 : 1.0;
  if (family == NormalFamily::linear && !e.clamp_normal_force && opening_share == 1.0) {
    // The damped oscillator in closed form (docs/model.md#contact-models-beyond-the-paper).
    const double L = -std::log(c.restitution);
    if (contact_time != nullptr) {
      c.k_N = m_pair * (M_PI * M_PI + L * L) / (c.contact_time * c.contact_time);
      c.gamma_N = 2 * L / c.contact_time;
    } else {
      const double omega0 = std::sqrt(c.k_N / m_pair);
      c.gamma_N = 2 * omega0 * L / std::sqrt(M_PI * M_PI + L * L);  // e = exp(-gamma pi / (2 omega))
    }
    return;
  }
  double strength;
  try {
    strength = damping_for_restitution(family, c.restitution, e.clamp_normal_force, opening_share);
  } catch (const std::domain_error&) {
    fail(*restitution, "is too small for any damping of this law to give; valid: 1e-4 < restitution <= 1");
  }
  if (contact_time != nullptr) {
    const double tau = dimensionless_collision(family, strength, e.clamp_normal_force, opening_share).contact_time;
    const double T = c.contact_time / tau;
    c.k_N = family == NormalFamily::linear ? m_pair / (T * T) : m_pair / (std::pow(T, 2.5) * std::sqrt(speed));
  }
  const double T = collision_time_scale(family, c.k_N, m_pair, speed);
  if (family == NormalFamily::hertz_tsuji)
    c.alpha = strength;
  else
    c.gamma_N = strength / T;
}

// An output's cadence in seconds becomes its step interval (the form every reader of the scene
// uses), so that changing integration.dt keeps the number of samples.
void resolve_output_cadence(Resolution& r) {
  const double dt = r.scene.integration.dt;
  for (const CadencePair& c : kCadences) {
    const Entry* every = r.find(c.every);
    if (every == nullptr) continue;
    const Entry& interval = r.at(c.interval);
    if (interval.origin != Origin::default_value)
      fail(*every, std::string(c.interval) + " is also given (" + interval.location() + "); give one of " +
                       std::string(c.interval) + " (steps) and " + std::string(c.every) + " (s)");
    const double seconds = *(r.*c.seconds);
    const double steps = seconds > 0 ? std::max(1.0, std::round(seconds / dt)) : 0.0;
    if (!(steps < static_cast<double>(std::numeric_limits<long>::max())))
      fail(*every, "is " + format_brief(seconds / dt) + " steps of integration.dt = " + format_brief(dt) +
                       " s, more than a run can count; valid: every / dt < 9.2e18");
    r.scene.output.*c.steps = static_cast<long>(steps);
  }
}

void apply_cross_key_rules(const LoadContext& context, Resolution& resolution) {
  resolve_output_cadence(resolution);
  resolve_effects(resolution);
  resolve_contact_constants(resolution);
  check_observables(resolution);
  check_rough_bed_fit(resolution);
  check_radius_distribution(resolution);
  check_lattice_disturbance(resolution);
  check_lattice_clears_bed(resolution);
  resolve_initial_file(context, resolution);
  resolve_step_count(context.source, resolution);
}

// ---------------------------------------------------------------------------------------------
// resolved_yaml

// A radius distribution as the mapping it was given as (fraction_of always written).
void emit_radius_distribution(YAML::Emitter& out, const RadiusDistribution& d) {
  out << YAML::Flow << YAML::BeginMap << YAML::Key << "distribution" << YAML::Value << to_string(d.law);
  for (const auto name : radius_sub_keys(d.law)) {
    out << YAML::Key << std::string(name) << YAML::Value;
    if (name == "fraction_of") out << to_string(d.fraction_basis);
    for (const RadiusSubKey& field : kRadiusSubKeys)
      if (field.name == name) out << format_exact(d.*field.field);
  }
  out << YAML::EndMap;
}

void emit_value(YAML::Emitter& out, const KeyDescriptor& key, const Value& value) {
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, double>) {
          out << format_exact(v);
        } else if constexpr (std::is_same_v<T, std::string>) {
          if (key.kind == ValueKind::text) out << YAML::DoubleQuoted;
          out << v;
        } else if constexpr (std::is_same_v<T, RadiusDistribution>) {
          emit_radius_distribution(out, v);
        } else {
          out << v;
        }
      },
      value);
}

std::string emit_resolved(const Resolution& resolution) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  std::string_view open_section;
  for (const auto& key : schema()) {
    const auto value = key.access.read(resolution.scene);
    if (!value) continue;
    const auto section = section_of(key.path);
    if (section != open_section) {
      if (!open_section.empty()) out << YAML::EndMap;
      if (!section.empty()) out << YAML::Key << std::string(section) << YAML::Value << YAML::BeginMap;
      open_section = section;
    }
    out << YAML::Key << std::string(leaf_of(key.path)) << YAML::Value;
    emit_value(out, key, *value);
    if (key.path == "contact.restitution" && value) {
      const Scene::Contact& c = resolution.scene.contact;
      const bool tsuji = c.normal_law == TsujiHertzNormal::scene_name;
      out << YAML::Comment(std::string("resolved: ") + (given(c.contact_time) ? "k_N = " + format_exact(c.k_N) + ", " : "") +
                           (tsuji ? "alpha = " + format_exact(c.alpha) : "gamma_N = " + format_exact(c.gamma_N)));
    }
    if (key.path == "integration.steps" && resolution.end_time) {
      out << YAML::Comment("from end_time = " + format_exact(*resolution.end_time) +
                           " s: steps = llround(end_time / dt)");
    }
    for (const CadencePair& c : kCadences)
      if (key.path == c.interval && resolution.*c.seconds)
        out << YAML::Comment("from " + std::string(leaf_of(c.every)) + " = " +
                             format_exact(*(resolution.*c.seconds)) + " s: steps = llround(every / dt), >= 1");
  }
  if (!open_section.empty()) out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

// ---------------------------------------------------------------------------------------------

LoadedScene load_scene(const std::string& text, const LoadContext& context,
                       const std::vector<std::string>& overrides) {
  check_size(text, context.source);
  check_no_nul(text, context.source);
  check_utf8(text, context.source);
  const YAML::Node root = parse_document(text, context.source);

  Resolution resolution;
  collect_entries(root, context, resolution);
  for (const auto& argument : overrides) apply_override(argument, resolution);
  resolve_keys(context.source, resolution);
  apply_cross_key_rules(context, resolution);

  LoadedScene loaded;
  loaded.scene = resolution.scene;
  loaded.source_path = context.source;
  loaded.verbatim_yaml = text;
  loaded.resolved_yaml = emit_resolved(resolution);
  loaded.overrides = overrides;
  return loaded;
}

std::string read_scene_bytes(const std::string& path) {
  require_regular_file(path, "scene file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open scene file '" + path + "': " + std::strerror(errno));
  std::string bytes(kMaxSceneBytes + 1, '\0');  // one byte more than allowed: enough to tell
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (in.bad()) throw IoError("cannot read scene file '" + path + "': " + std::strerror(errno));
  bytes.resize(static_cast<std::size_t>(in.gcount()));
  return bytes;
}

std::string pad(std::string_view text, std::size_t width) {
  std::string padded(text);
  if (padded.size() < width) padded.append(width - padded.size(), ' ');
  return padded + "  ";
}

std::string presence_text(const KeyDescriptor& key) {
  switch (key.presence) {
    case Presence::required:
      return "required";
    case Presence::conditional:
      return "conditional";
    case Presence::defaulted:
      return "default " + std::string(key.default_yaml);
  }
  return {};
}

}  // namespace

void require_regular_file(const std::string& path, const std::string& what) {
  std::error_code error;
  const auto status = std::filesystem::status(path, error);
  if (status.type() == std::filesystem::file_type::not_found)
    throw IoError("cannot open " + what + " '" + path + "': no such file");
  if (error) throw IoError("cannot read " + what + " '" + path + "': " + error.message());
  if (status.type() != std::filesystem::file_type::regular)
    throw IoError("cannot read " + what + " '" + path + "': it is " + std::string(file_kind(status.type())) +
                  ", not a regular file");
}

LoadedScene load_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  const std::string bytes = read_scene_bytes(path);
  const LoadContext context{path, std::filesystem::absolute(path).parent_path()};
  return load_scene(bytes, context, overrides);
}

LoadedScene load_scene_text(const std::string& yaml_text, const std::string& source_name,
                            const std::vector<std::string>& overrides) {
  const LoadContext context{source_name, std::filesystem::current_path()};
  return load_scene(yaml_text, context, overrides);
}

std::string without_sections(const std::string& yaml_text, const std::vector<std::string>& sections) {
  YAML::Node root = YAML::Load(yaml_text);
  if (!root.IsMap()) return yaml_text;
  for (const std::string& section : sections) root.remove(section);
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

std::string describe_schema() {
  std::string text;
  for (const auto& key : schema()) {
    text += pad(key.path, 28) + pad(kind_name(key.kind), 8) + pad(key.unit.empty() ? "-" : key.unit, 11) +
            pad(presence_text(key), 20) + with_rule(range_text(key), key) + "\n";
  }
  return text;
}

}  // namespace chute
