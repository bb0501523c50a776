// What two threads can give on this machine, as the ceiling for chute-sim's --threads 2:
// a compute-bound loop (independent chains of multiply-adds, square roots and divisions in
// registers, the arithmetic of a contact law, no memory traffic) and a bandwidth-bound loop (a
// STREAM-style triad over three 128 MiB arrays per run), each at 1 and 2 OpenMP threads doing the
// same total work. Prints the rates and the two-thread speed-up of each, best of 7 repetitions.
//   g++ -O3 -march=native -fopenmp bench/two_cores.cpp -o /tmp/two_cores && /tmp/two_cores
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Each thread runs its share of `lanes` independent chains; x <- sqrt(x * a + b) / (x + c)
// keeps every value finite and near 1, and the compiler vectorises over the lanes.
double compute_bound(int threads, long steps) {
  constexpr int kLanes = 64;
  double sink = 0;
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(threads) reduction(+ : sink)
  {
    double x[kLanes];
    for (int l = 0; l < kLanes; ++l) x[l] = 1.0 + 1e-3 * l + omp_get_thread_num();
    const long mine = steps / omp_get_num_threads();
    for (long s = 0; s < mine; ++s)
#pragma GCC ivdep
      for (int l = 0; l < kLanes; ++l) x[l] = std::sqrt(x[l] * 1.0000001 + 0.5) / (x[l] + 0.25);
    for (int l = 0; l < kLanes; ++l) sink += x[l];
  }
  const double s = seconds_since(t0);
  if (!(sink > 0)) std::printf("unexpected sum\n");
  return static_cast<double>(steps) * kLanes / s;  // chain updates per second
}

double bandwidth_bound(int threads, std::vector<double>& a, std::vector<double>& b, std::vector<double>& c) {
  const long n = static_cast<long>(a.size());
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for num_threads(threads) schedule(static)
  for (long i = 0; i < n; ++i) c[i] = a[i] + 2.0 * b[i];
  const double s = seconds_since(t0);
  return 3.0 * sizeof(double) * static_cast<double>(n) / s;  // bytes per second, write-allocate not counted
}

}  // namespace

int main() {
  const long steps = 4000000;
  const std::size_t n = std::size_t{1} << 24;
  std::vector<double> a(n), b(n), c(n);
#pragma omp parallel for num_threads(2) schedule(static)  // first touch by both threads, as the runs use them
  for (long i = 0; i < static_cast<long>(n); ++i) a[i] = 1.0, b[i] = 2.0, c[i] = 0.0;
  double compute[3] = {0, 0, 0}, stream[3] = {0, 0, 0};
  for (int repeat = 0; repeat < 7; ++repeat)
    for (int threads : {1, 2}) {  // alternating, so that a change of the machine's load hits both
      compute[threads] = std::max(compute[threads], compute_bound(threads, steps));
      stream[threads] = std::max(stream[threads], bandwidth_bound(threads, a, b, c));
    }
  std::printf("compute-bound: 1 thread %.3e updates/s, 2 threads %.3e, speed-up %.2f\n", compute[1], compute[2],
              compute[2] / compute[1]);
  std::printf("bandwidth-bound: 1 thread %.1f GB/s, 2 threads %.1f GB/s, speed-up %.2f\n", stream[1] / 1e9,
              stream[2] / 1e9, stream[2] / stream[1]);
  return c[n / 2] == 5.0 ? 0 : 1;
}
