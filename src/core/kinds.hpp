#pragma once
// The kinds a run reports, each with its one name: how a run ended (/parameters/run_status) and
// which guard tripped (/failure, the exit-3 message). Code compares the enums; the names exist
// only for the file and the messages, so a list of them cannot drift from the code.

#include <array>
#include <optional>
#include <string_view>
#include <utility>

namespace chute {

enum class RunStatus { running, completed, steady_state, interrupted, numerical_failure, io_failure };

inline constexpr std::array<std::pair<RunStatus, std::string_view>, 6> kRunStatusNames = {{
    {RunStatus::running, "running"},
    {RunStatus::completed, "completed"},
    {RunStatus::steady_state, "steady_state"},
    {RunStatus::interrupted, "interrupted"},
    {RunStatus::numerical_failure, "numerical_failure"},
    {RunStatus::io_failure, "io_failure"},
}};

// A run that reached its end: all steps, or the steady state the scene asked to stop at.
constexpr bool finished_normally(RunStatus s) { return s == RunStatus::completed || s == RunStatus::steady_state; }

enum class Guard { non_finite_state, overlap, step_length, below_bed, energy_balance };

inline constexpr std::array<std::pair<Guard, std::string_view>, 5> kGuardNames = {{
    {Guard::non_finite_state, "non-finite state"},
    {Guard::overlap, "overlap"},
    {Guard::step_length, "step length"},
    {Guard::below_bed, "below the bed"},
    {Guard::energy_balance, "energy balance"},
}};

template <class Kind, std::size_t N>
constexpr std::string_view name_in(const std::array<std::pair<Kind, std::string_view>, N>& table, Kind kind) {
  for (const auto& [k, name] : table)
    if (k == kind) return name;
  return "unknown";
}
template <class Kind, std::size_t N>
constexpr std::optional<Kind> kind_in(const std::array<std::pair<Kind, std::string_view>, N>& table,
                                      std::string_view name) {
  for (const auto& [k, n] : table)
    if (n == name) return k;
  return std::nullopt;
}

constexpr std::string_view name_of(RunStatus s) { return name_in(kRunStatusNames, s); }
constexpr std::string_view name_of(Guard g) { return name_in(kGuardNames, g); }
constexpr std::optional<RunStatus> run_status_named(std::string_view name) { return kind_in(kRunStatusNames, name); }

}  // namespace chute
