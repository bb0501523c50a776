// Inputs found by fuzzing the scene loader (fuzz/scene_loader_fuzz.cpp, scripts/tools/fuzz.sh) and
// hand-made nasty inputs: each must end in a clean SceneError (or load), never in a crash, a
// hang, a runaway allocation or another exception. Every input is first loaded in a forked
// child with a time and memory limit, so that a regression fails the test instead of hanging
// or killing the suite; the message is then checked in process.

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "scene/scene_loader.hpp"

using Catch::Matchers::Contains;
using namespace std::string_literals;

namespace {

const std::string kMinimal =
    "chute:\n"
    "  angle_deg: 20\n"
    "bed:\n"
    "  type: smooth\n"
    "integration:\n"
    "  dt: 0.001\n"
    "  steps: 1000\n";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  return text;
}

std::string repeated(const std::string& piece, std::size_t times) {
  std::string text;
  text.reserve(piece.size() * times);
  for (std::size_t i = 0; i < times; ++i) text += piece;
  return text;
}

enum class Outcome { loaded, scene_error, io_error, other_exception, crashed, timed_out };

std::ostream& operator<<(std::ostream& os, Outcome o) {
  constexpr const char* names[] = {"loaded", "SceneError", "IoError", "another exception", "crashed", "timed out"};
  return os << names[static_cast<int>(o)];
}

// Loads `text` in a forked child limited to `seconds` of CPU and 1 GiB of address space.
Outcome load_isolated(const std::string& text, const std::vector<std::string>& overrides = {},
                      int seconds = 10) {
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const rlimit cpu{static_cast<rlim_t>(seconds), static_cast<rlim_t>(seconds)};
    ::setrlimit(RLIMIT_CPU, &cpu);  // SIGXCPU, then SIGKILL at the hard limit
    const rlimit memory{1UL << 30, 1UL << 30};
    ::setrlimit(RLIMIT_AS, &memory);  // a runaway allocation throws bad_alloc
    int code = 0;
    try {
      (void)chute::load_scene_text(text, "fuzz.yaml", overrides);
      code = 0;
    } catch (const chute::SceneError&) {
      code = 2;
    } catch (const chute::IoError&) {
      code = 4;
    } catch (...) {
      code = 70;
    }
    ::_exit(code);
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  if (WIFSIGNALED(status)) {
    return WTERMSIG(status) == SIGXCPU || WTERMSIG(status) == SIGKILL ? Outcome::timed_out : Outcome::crashed;
  }
  switch (WEXITSTATUS(status)) {
    case 0:
      return Outcome::loaded;
    case 2:
      return Outcome::scene_error;
    case 4:
      return Outcome::io_error;
    default:
      return Outcome::other_exception;
  }
}

// The SceneError message for `text` (call only after load_isolated said scene_error).
std::string message_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    (void)chute::load_scene_text(text, "fuzz.yaml", overrides);
  } catch (const chute::SceneError& e) {
    return e.what();
  }
  FAIL("loaded although a SceneError was expected");
  return {};
}

double seconds_to_load(const std::string& text, const std::vector<std::string>& overrides = {}) {
  const auto t0 = std::chrono::steady_clock::now();
  try {
    (void)chute::load_scene_text(text, "fuzz.yaml", overrides);
  } catch (const chute::SceneError&) {
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Case {
  const char* what;
  std::string text;
  Outcome expected;
  std::string message;  // part of the SceneError message ("" when loaded)
};

void check_cases(const std::vector<Case>& cases) {
  for (const Case& c : cases) {
    INFO(c.what << " (" << c.text.size() << " bytes): " << c.text.substr(0, 120));
    const Outcome got = load_isolated(c.text);
    REQUIRE(got == c.expected);
    if (got == Outcome::scene_error && !c.message.empty()) CHECK_THAT(message_of(c.text), Contains(c.message));
  }
}

}  // namespace

// libFuzzer found this within seconds (timeout, memory growing without bound): yaml-cpp 0.7's
// LoadAll never consumes a ',' where a top-level node should start and appends empty documents
// forever (yaml-cpp issue #1040). The loader now drives the parser itself and stops.
TEST_CASE("fuzz finding: a stray comma where the document starts is malformed YAML - not a hang", "[fuzz]") {
  const std::string found =
      "# A sVmall# Two discs colliding head-output:\x0a  , fast scene for a first run (a few seconds): chut104 "
      "discs on the smooth bed at 20 degrees,t: 100\x0a  radius: 10.0          # m; why 10 m: docs/ ee periodic "
      "box (no bed, small,";
  const std::vector<Case> cases = {
      {"the fuzzer's input", found, Outcome::scene_error, "fuzz.yaml:2: malformed YAML: unexpected ','"},
      {"minimised", ",", Outcome::scene_error, "fuzz.yaml:1: malformed YAML: unexpected ',' where a node should start (column 1)"},
      {"indented", "   ,", Outcome::scene_error, "(column 4)"},
      {"two", ", ,", Outcome::scene_error, "unexpected ','"},
      {"before a scalar", ",a", Outcome::scene_error, "unexpected ','"},
      {"after an anchor", "&a ,", Outcome::scene_error, "unexpected ','"},
      {"after a tag", "!t ,", Outcome::scene_error, "unexpected ','"},
      {"after a document start", "--- ,", Outcome::scene_error, "unexpected ','"},
      {"after a flow sequence", "[a], b", Outcome::scene_error, "unexpected ','"},
      {"after a flow mapping", "{chute: {angle_deg: 20}}\n,", Outcome::scene_error, "fuzz.yaml:2: malformed YAML"},
      {"after a document end", kMinimal + "...\n,\n", Outcome::scene_error, "fuzz.yaml:9: malformed YAML"},
      {"a second document still says so", kMinimal + "---\nseed: 3\n", Outcome::scene_error,
       "fuzz.yaml:9: a second YAML document"},
  };
  check_cases(cases);
  CHECK(seconds_to_load(found) < 1.0);
}

// Found by hand while writing the cases below: an unknown key is compared with every schema
// key by edit distance, a table of key length x candidate length per candidate. A megabyte-
// long explicit key took 27 s and 250 MB; keys that cannot be within the suggestion tolerance
// are now skipped by their length alone.
TEST_CASE("fuzz finding: a megabyte-long unknown key is rejected at once without a suggestion", "[fuzz]") {
  const std::string key(1'000'000, 'x');
  const std::string explicit_key = "? " + key + "\n: 1\n";
  REQUIRE(load_isolated(explicit_key) == Outcome::scene_error);
  CHECK(seconds_to_load(explicit_key) < 2.0);
  const std::string message = message_of(explicit_key);
  CHECK_THAT(message, Contains("fuzz.yaml:1: unknown key 'xxxx"));
  CHECK_THAT(message, Contains("valid top-level keys: chute, bed"));
  const std::string in_section = "chute:\n  ? " + key + "\n  : 1\n";
  REQUIRE(load_isolated(in_section) == Outcome::scene_error);
  CHECK_THAT(message_of(in_section), Contains("valid keys in chute: angle_deg, length_R, gravity"));
  const std::vector<std::string> long_set = {std::string(120'000, 'z') + "=1"};
  REQUIRE(load_isolated(kMinimal, long_set) == Outcome::scene_error);
  CHECK(seconds_to_load(kMinimal, long_set) < 2.0);
  // Suggestions for ordinary typos are unchanged.
  CHECK_THAT(message_of(replaced(kMinimal, "angle_deg", "angel_deg")), Contains("did you mean 'chute.angle_deg'?"));
  CHECK_THAT(message_of(kMinimal, {"integration.stps=3"}), Contains("did you mean 'integration.steps'?"));
}

// A NUL inside a quoted initial.file would reach fopen/H5Fopen as a shorter path ("a\0b"
// opens "a"), and a NUL in any echoed value cut the message short where main prints it.
TEST_CASE("fuzz finding: NUL characters are rejected or shown - never cut a message or a path", "[fuzz]") {
  const std::string file_with_nul = kMinimal + "initial:\n  kind: file\n  file: \"a\\0b.csv\"\n";
  REQUIRE(load_isolated(file_with_nul) == Outcome::scene_error);
  const std::string message = message_of(file_with_nul);
  CHECK_THAT(message, Contains("fuzz.yaml:10: initial.file = \"a\\x00b.csv\": contains a NUL character"));
  CHECK(message.find('\0') == std::string::npos);
  const std::string number_with_nul = replaced(kMinimal, "angle_deg: 20", "angle_deg: \"2\\x000\"");
  REQUIRE(load_isolated(number_with_nul) == Outcome::scene_error);
  CHECK_THAT(message_of(number_with_nul), Contains("chute.angle_deg = \"2\\x000\": expected a number, got a quoted string"));
}

TEST_CASE("nasty scenes: deep nesting ends in a SceneError", "[fuzz]") {
  std::string deep_block;
  for (int depth = 0; depth < 700; ++depth) deep_block += std::string(static_cast<std::size_t>(depth), ' ') + "a:\n";
  check_cases({
      {"100000 open brackets", repeated("[", 100'000), Outcome::scene_error, "malformed YAML"},
      {"100000 open braces", repeated("{", 100'000), Outcome::scene_error, "malformed YAML"},
      {"100000 closed brackets", repeated("[", 100'000) + repeated("]", 100'000), Outcome::scene_error, "malformed YAML"},
      {"20000 nested block sequences", repeated("- ", 20'000) + "x\n", Outcome::scene_error, "malformed YAML"},
      {"700 nested block mappings", deep_block, Outcome::scene_error, "malformed YAML"},
      {"a value nested 400 deep", replaced(kMinimal, "20", repeated("[", 400) + repeated("]", 400)), Outcome::scene_error,
       "expected a number, got a sequence"},
      {"a value nested 600 deep", replaced(kMinimal, "20", repeated("[", 600) + repeated("]", 600)), Outcome::scene_error,
       "malformed YAML"},
      {"a section nested in itself", "chute: {chute: {chute: {angle_deg: 1}}}\n", Outcome::scene_error,
       "unknown key 'chute.chute'"},
  });
}

TEST_CASE("nasty scenes: huge - tiny and oddly written numbers end in a SceneError", "[fuzz]") {
  const auto with = [](const std::string& from, const std::string& to) { return replaced(kMinimal, from, to); };
  check_cases({
      {"1e309", with("angle_deg: 20", "angle_deg: 1e309"), Outcome::scene_error, "1e309: not a finite number"},
      {"-1e309", with("angle_deg: 20", "angle_deg: -1e309"), Outcome::scene_error, "not a finite number"},
      {"1e-400", with("dt: 0.001", "dt: 1e-400"), Outcome::scene_error, "1e-400: not a finite number"},
      // A subnormal dt passes "> 0" but is a zero to dt^2: the run would compute nothing.
      {"the smallest denormal", with("dt: 0.001", "dt: 4.9e-324"), Outcome::scene_error,
       "integration.dt = 4.9e-324: a subnormal number, too small to compute with"},
      {"the smallest normal dt loads", with("dt: 0.001", "dt: 2.2250738585072014e-308"), Outcome::loaded, ""},
      {"100000 digits", with("angle_deg: 20", "angle_deg: " + repeated("9", 100'000)), Outcome::scene_error,
       "not a finite number"},
      {"100000 fraction digits underflow", with("angle_deg: 20", "angle_deg: 0." + repeated("0", 100'000) + "1"),
       Outcome::scene_error, "not a finite number"},
      {"an integer of 100000 digits", with("steps: 1000", "steps: " + repeated("9", 100'000)), Outcome::scene_error,
       "out of range"},
      {"steps 2^63", with("steps: 1000", "steps: 9223372036854775808"), Outcome::scene_error, "out of range"},
      {"steps 2^63-1 loads", with("steps: 1000", "steps: 9223372036854775807"), Outcome::loaded, ""},
      {"seed 2^64", kMinimal + "seed: 18446744073709551616\n", Outcome::scene_error, "out of range"},
      {"seed -0 loads", kMinimal + "seed: -0\n", Outcome::loaded, ""},
      {"end_time / dt beyond a long", with("steps: 1000", "end_time: 1e300"), Outcome::scene_error,
       "more than a run can count"},
      {"hexadecimal", with("angle_deg: 20", "angle_deg: 0x14"), Outcome::scene_error, "0x14: not a number"},
      {"octal", with("steps: 1000", "steps: 0o17"), Outcome::scene_error, "not a number"},
      {".nan", with("angle_deg: 20", "angle_deg: .NaN"), Outcome::scene_error, "not a finite number"},
      {"-.inf", with("angle_deg: 20", "angle_deg: -.inf"), Outcome::scene_error, "not a finite number"},
      {"a 200000-element sequence", with("angle_deg: 20", "angle_deg: [" + repeated("1,", 200'000) + "1]"),
       Outcome::scene_error, "expected a number, got a sequence"},
  });
}

TEST_CASE("nasty scenes: NUL bytes - bad UTF-8 and odd line ends", "[fuzz]") {
  check_cases({
      // Rejected before parsing: yaml-cpp ends a comment at a NUL, and the stored scene would be cut there.
      {"a NUL first", "\0"s + kMinimal, Outcome::scene_error, "fuzz.yaml:1: a NUL byte (column 1)"},
      {"a NUL last", kMinimal + "\0"s, Outcome::scene_error, "fuzz.yaml:8: a NUL byte (column 1)"},
      {"a NUL inside a plain number", replaced(kMinimal, "20", "2\0"s + "0"), Outcome::scene_error,
       "fuzz.yaml:2: a NUL byte (column 15)"},
      {"a NUL in a comment", kMinimal + "# a comment \0 and more\n"s, Outcome::scene_error,
       "fuzz.yaml:8: a NUL byte (column 13); scene files are text and hold no NUL bytes"},
      {"only NULs", std::string(4096, '\0'), Outcome::scene_error, ""},
      {"an overlong slash", replaced(kMinimal, "20", "\xc0\xaf"), Outcome::scene_error, "byte 0xc0 is not valid UTF-8"},
      {"a surrogate in a comment", kMinimal + "# \xed\xa0\x80\n", Outcome::scene_error, "fuzz.yaml:8: byte 0xa0"},
      {"a truncated sequence at the end", kMinimal + "\xe2\x82", Outcome::scene_error, "byte 0xe2 is not valid UTF-8"},
      {"a byte order mark loads", "\xef\xbb\xbf" + kMinimal, Outcome::loaded, ""},
      {"CRLF line ends load", "chute:\r\n  angle_deg: 20\r\nbed:\r\n  type: smooth\r\nintegration:\r\n  dt: 0.001\r\n  steps: 1\r\n",
       Outcome::loaded, ""},
      {"CR-only line ends", "chute:\r  angle_deg: 20\rbed:\r  type: smooth\r", Outcome::scene_error, "malformed YAML"},
      {"tab indentation", replaced(kMinimal, "  angle_deg", "\tangle_deg"), Outcome::scene_error, "malformed YAML"},
  });
}

TEST_CASE("nasty scenes: anchors and aliases - recursive ones included", "[fuzz]") {
  // Ten levels of ten aliases each inside one value: 10^10 elements if anything expanded them.
  std::string laughs = "[&a0 [x, x, x, x, x, x, x, x, x, x]";
  for (int i = 1; i < 10; ++i) {
    laughs += ", &a" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) laughs += (k ? ", *a" : "*a") + std::to_string(i - 1);
    laughs += "]";
  }
  laughs += "]";
  check_cases({
      {"a sequence containing itself", replaced(kMinimal, "20", "&a [*a]"), Outcome::scene_error,
       "chute.angle_deg = &1 [*1]: expected a number, got a sequence"},
      {"a mapping containing itself", replaced(kMinimal, "  angle_deg: 20\n", "  angle_deg: &m {a: *m}\n"),
       Outcome::scene_error, "expected a number, got a mapping"},
      {"a section that is its own value", "chute: &c\n  angle_deg: 20\n  length_R: *c\n", Outcome::scene_error,
       "chute.length_R = &1"},
      {"billion laughs", replaced(kMinimal, "20", laughs), Outcome::scene_error,
       "chute.angle_deg = [&1 [x, x, x, x, x, x, x, x, x, x], &2 [*1, *"},
      {"an undefined alias", replaced(kMinimal, "20", "*nowhere"), Outcome::scene_error,
       "malformed YAML: the referenced anchor is not defined"},
      {"an alias as a whole section", kMinimal + "output: &o {energy_interval: 1}\ncontact: *o\n", Outcome::scene_error,
       "unknown key 'contact.energy_interval'"},
      {"a merge key is no YAML 1.2", replaced(kMinimal, "integration:\n", "integration:\n  <<: {dt: 1}\n"),
       Outcome::scene_error, "unknown key 'integration.<<'"},
      {"an anchored value used twice loads", replaced(kMinimal, "  angle_deg: 20\n", "  angle_deg: &x 20\n  length_R: *x\n"),
       Outcome::loaded, ""},
      {"an anchor without a name", "&", Outcome::scene_error, "malformed YAML"},
      {"an alias without a name", "*", Outcome::scene_error, "malformed YAML"},
  });
}

TEST_CASE("nasty scenes: tags and directives", "[fuzz]") {
  const auto with = [](const std::string& from, const std::string& to) { return replaced(kMinimal, from, to); };
  check_cases({
      {"!!binary", with("20", "!!binary aGVsbG8="), Outcome::scene_error, "expected a number, got a string"},
      {"!!float is not a plain number", with("20", "!!float 20"), Outcome::scene_error, "expected a number"},
      {"a local tag", with("20", "!celsius 20"), Outcome::scene_error, "expected a number"},
      {"a verbatim tag", with("20", "!<tag:example.com,2000:x> 20"), Outcome::scene_error, "expected a number"},
      {"a %TAG handle", "%TAG !e! tag:example.com,2000:\n---\n" + with("20", "!e!deg 20"), Outcome::scene_error,
       "fuzz.yaml:4: chute.angle_deg"},
      {"an undefined tag handle", with("20", "!u!x 20"), Outcome::scene_error, ""},
      {"two tags", with("20", "!!str !!int 20"), Outcome::scene_error, "malformed YAML"},
      {"%YAML 9.9", "%YAML 9.9\n---\n" + kMinimal, Outcome::scene_error, "malformed YAML: YAML major version too large"},
      {"a tagged section loads", with("chute:\n", "chute: !!map\n"), Outcome::loaded, ""},
      {"a tagged choice loads", with("smooth", "!!str smooth"), Outcome::loaded, ""},
      {"a lone !", "!", Outcome::scene_error, "the scene is empty"},
      {"a lone %", "%", Outcome::scene_error, "the scene is empty"},
  });
}

TEST_CASE("nasty scenes: keys - sizes and documents at the limits", "[fuzz]") {
  std::string exactly_1mib = kMinimal + "#";
  exactly_1mib += std::string(1024 * 1024 - exactly_1mib.size() - 1, 'x') + "\n";
  REQUIRE(exactly_1mib.size() == 1024 * 1024);
  check_cases({
      {"1 MiB loads", exactly_1mib, Outcome::loaded, ""},
      {"1 MiB + 1 byte", exactly_1mib + "\n", Outcome::scene_error, "fuzz.yaml: larger than 1 MiB"},
      {"a plain key longer than 1024", std::string(5000, 'k') + ": 1\n", Outcome::scene_error, "malformed YAML"},
      {"a quoted key of 100000", std::string(1, '"').append(100'000, 'k').append("\": 1\n"), Outcome::scene_error, "malformed YAML"},
      {"an empty key", "\"\": 1\n" + kMinimal, Outcome::scene_error, "unknown key ''"},
      {"a null key", ": 1\n" + kMinimal, Outcome::scene_error, "unknown key ''"},
      {"a sequence as key", "? [a, b]\n: 1\n" + kMinimal, Outcome::scene_error,
       "a key in the top level is a sequence; keys must be plain names"},
      {"a mapping as key in a section", replaced(kMinimal, "  angle_deg: 20", "  ? {a: 1}\n  : 20"),
       Outcome::scene_error, "a key in section 'chute' is a mapping"},
      {"200000 empty documents", repeated("---\n", 200'000), Outcome::scene_error, "the scene is empty"},
      {"a scene and 200000 empty documents", kMinimal + repeated("---\n", 200'000), Outcome::scene_error,
       "fuzz.yaml:8: a second YAML document"},
      {"a duplicate key 10000 times", repeated("seed: 1\n", 10'000), Outcome::scene_error,
       "fuzz.yaml:2: duplicate key 'seed' (first given at line 1)"},
      {"an unclosed flow mapping", "chute: {angle_deg: 20,\n", Outcome::scene_error, "malformed YAML"},
      {"a literal block as a choice", replaced(kMinimal, "smooth", "|\n    smooth"), Outcome::scene_error,
       "bed.type = \"smooth\\x0a\": not a valid choice"},
  });
}

TEST_CASE("nasty scenes: --set values that are not YAML scalars", "[fuzz]") {
  const std::vector<std::pair<std::string, std::string>> overrides = {
      {"chute.angle_deg=[1", "not a YAML value"},
      {"chute.angle_deg={", "not a YAML value"},
      {"chute.angle_deg=,", "not a YAML value (unexpected ','"},
      {"chute.angle_deg=&a [*a]", "expected a number, got a sequence"},
      {"chute.angle_deg=*a", "not a YAML value"},
      {"chute.angle_deg=20\n---\n1", "not a YAML value (a second document)"},
      {"chute.angle_deg=" + repeated("[", 100'000), "not a YAML value"},
      {"chute=3", "'chute' is a section"},
      {"=1", "expected dotted.key=value"},
      {"seed", "expected dotted.key=value"},
      {"seed=\xff", "byte 0xff is not valid UTF-8"},
  };
  for (const auto& [argument, expected] : overrides) {
    INFO("--set " << argument.substr(0, 80));
    REQUIRE(load_isolated(kMinimal, {argument}) == Outcome::scene_error);
    CHECK_THAT(message_of(kMinimal, {argument}), Contains(expected));
  }
}

// The harness's other invariant: what a loaded scene records as resolved YAML (stored in every
// output file as the run's full description) loads again, to the same text but for the comment
// on a step count that came from end_time.
std::string without_comments(const std::string& yaml) {
  std::istringstream in(yaml);
  std::string line, text;
  while (std::getline(in, line)) text += line.substr(0, line.find("  #")) + "\n";
  return text;
}

TEST_CASE("fuzz invariant: the resolved YAML of a loaded scene reloads to itself", "[fuzz]") {
  std::vector<std::string> paths;
  for (const char* config : {"quick-smooth-20.yaml", "paper-smooth-20.yaml", "paper-rough-20.yaml",
                             "paper-steady-10.yaml", "two-disc-collision.yaml", "bidisperse-rough-20.yaml"})
    paths.push_back(std::string(CHUTE_SOURCE_DIR) + "/configs/" + config);
  for (const char* seed : {"minimal.yaml", "every-key.yaml", "file-start.yaml", "radius-distribution.yaml"})
    paths.push_back(std::string(CHUTE_SOURCE_DIR) + "/tests/fuzz/seeds/" + seed);
  for (const std::string& path : paths) {
    INFO(path);
    const chute::LoadedScene first = chute::load_scene_file(path);
    const chute::LoadedScene again = chute::load_scene_text(first.resolved_yaml, "resolved.yaml");
    CHECK(again.resolved_yaml == without_comments(first.resolved_yaml));
  }
}
