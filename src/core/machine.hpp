#pragma once
// The machine a run has: its physical memory, the budget that sizes are held against before
// anything is allocated.

#include <unistd.h>

#include <cmath>

namespace chute {

// sysconf(_SC_PHYS_PAGES) * the page size; infinite when unknown (no limit rather than a false one).
inline double physical_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return INFINITY;
  return static_cast<double>(pages) * static_cast<double>(page);
}

}  // namespace chute
