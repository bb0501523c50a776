#pragma once
// Numbers as messages print them: four significant digits, however large or small.

#include <cstdio>
#include <string>

namespace chute {

inline std::string brief(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace chute
