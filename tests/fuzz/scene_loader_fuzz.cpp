// libFuzzer target for the scene loader (src/scene/scene_loader.cpp, the only user of yaml-cpp).
// Run it with scripts/tools/fuzz.sh. Every input is handed to load_scene_text as YAML text: a clean
// rejection is a chute::SceneError (or chute::IoError); anything else is a finding: another
// exception escaping (abort below), a crash, a sanitizer report (ASan/UBSan), a timeout or a
// memory blow-up. Only the loader runs: derive_quantities would build beds and be slow.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "scene/scene_loader.hpp"

namespace {

// --set style overrides exercised alongside the file, chosen by the first input byte so the
// fuzzer reaches apply_override as well (most inputs get none).
const std::vector<std::vector<std::string>>& override_sets() {
  static const std::vector<std::vector<std::string>> sets = {
      {},
      {"integration.steps=10"},
      {"integration.end_time=1e-3"},
      {"chute.angle_deg=[1"},
      {"initial.file=x.csv", "initial.kind=file"},
      {"seed=18446744073709551616"},
      {"chute=3"},
      {"=1"},
  };
  return sets;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> overrides;
  std::string text(reinterpret_cast<const char*>(data), size);
  // Inputs starting with the byte 0x01..0x07 select an override set and drop that byte;
  // every other input (all text a user could write) is loaded as is, without overrides.
  if (size > 0 && data[0] >= 1 && data[0] < override_sets().size()) {
    overrides = override_sets()[data[0]];
    text.erase(0, 1);
  }
  try {
    const chute::LoadedScene loaded = chute::load_scene_text(text, "fuzz", overrides);
    // A loaded scene must be self-consistent: re-loading its resolved YAML must succeed.
    try {
      (void)chute::load_scene_text(loaded.resolved_yaml, "fuzz-resolved");
    } catch (const chute::SceneError& e) {
      // initial.file relative paths and steps/end_time are the only things that do not
      // round-trip trivially; a rejection of the resolved text is still a finding.
      std::fprintf(stderr, "resolved YAML of a loaded scene is rejected: %s\n---\n%s---\n", e.what(),
                   loaded.resolved_yaml.c_str());
      std::abort();
    }
  } catch (const chute::SceneError&) {
  } catch (const chute::IoError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception escaped load_scene_text: %s\n", e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "unexpected non-std exception escaped load_scene_text\n");
    std::abort();
  }
  return 0;
}
