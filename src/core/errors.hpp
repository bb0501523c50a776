#pragma once
// Failures a user can act on. Library code throws; main.cpp alone turns these into a message
// and an exit code (so every error path stays testable).

#include <stdexcept>
#include <string>

namespace chute {

// Process exit codes, documented in the README.
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 1,           // command line itself malformed (unknown flag, missing argument)
  kExitBadScene = 2,        // scene rejected before any work started
  kExitNumericalFailure = 3,// run stopped: state became non-finite / unphysical
  kExitIoFailure = 4,       // reading an input file or writing the output failed
  kExitInterrupted = 5,     // SIGINT/SIGTERM: the file holds everything up to the stop
  kExitInternal = 70,       // a bug (sysexits' EX_SOFTWARE)
};

// A scene value that cannot be used. `key` is the dotted path (e.g. "chute.angle_deg"),
// `line` the 1-based line in the scene file (0 when the value came from --set or a default).
class SceneError : public std::runtime_error {
 public:
  SceneError(std::string key, int line, const std::string& message)
      : std::runtime_error(message), key_(std::move(key)), line_(line) {}
  const std::string& key() const { return key_; }
  int line() const { return line_; }

 private:
  std::string key_;
  int line_;
};

// A command that cannot apply to its input (e.g. resuming a run that completed): exit 1.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class NumericalFailure : public std::runtime_error {
 public:
  NumericalFailure(long step, const std::string& message)
      : std::runtime_error(message), step_(step) {}
  long step() const { return step_; }

 private:
  long step_;
};

}  // namespace chute
