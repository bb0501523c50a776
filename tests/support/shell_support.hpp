#pragma once
// Running commands (the CLI, h5dump, /usr/bin/python3) from tests, and fresh temp folders.

#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <string>

namespace chute::testing {

struct ShellResult {
  int code;            // exit status; -1 when killed by a signal
  int signal;          // the signal that ended it, 0 when it exited
  std::string output;  // stdout and stderr
};

inline ShellResult shell(const std::string& command) {
  std::string out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  REQUIRE(pipe);
  char buf[4096];
  while (std::size_t got = std::fread(buf, 1, sizeof buf, pipe)) out.append(buf, got);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, WIFSIGNALED(status) ? WTERMSIG(status) : 0, out};
}

// An empty folder of its own for one test (per process, so parallel ctest runs do not collide).
inline std::filesystem::path fresh_test_dir(const std::string& suite, const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("chute-" + suite + "-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace chute::testing
