// The machine's single-core streaming rate (a STREAM-style triad, c = a + 2 b over three
// 128 MiB arrays), the ceiling docs/reports/performance.md compares the 10^6-disc step against.
//   g++ -O3 -march=native bench/triad.cpp -o /tmp/triad && /tmp/triad
#include <chrono>
#include <cstdio>
#include <vector>

int main() {
  const std::size_t n = std::size_t{1} << 24;
  std::vector<double> a(n, 1.0), b(n, 2.0), c(n, 0.0);
  double best = 0;
  for (int repeat = 0; repeat < 5; ++repeat) {
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < n; ++i) c[i] = a[i] + 2.0 * b[i];
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::max(best, 3.0 * sizeof(double) * static_cast<double>(n) / s);
  }
  std::printf("triad: %.1f GB/s (best of 5; 2 reads + 1 write of 8 B per element, write-allocate not counted)\n",
              best / 1e9);
  return c[n / 2] == 5.0 ? 0 : 1;
}
