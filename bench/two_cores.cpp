// What two threads can give on this machine, as the ceiling for chute-sim's --threads 2:
// a compute-bound loop (independent chains of multiply-adds, square roots and divisions in
// registers, the arithmetic of a contact law, no memory traffic) and a bandwidth-bound loop (a
// STREAM-style triad over three 128 MiB arrays per run), each at 1 and 2 OpenMP threads doing the
// same total work, and a cache-bound loop (gathers by index from 8 MiB, as the pair loop reads
// its partners). Prints the rates and the two-thread speed-up of each, best of the repetitions
// (7, or the first argument).
//   g++ -O3 -march=native -fopenmp bench/two_cores.cpp -o /tmp/two_cores && /tmp/two_cores [repetitions]
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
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

// Gathers by index from one shared table of 8 MiB (the size of the discs and pairs a step of
// 40 000 discs reads): each thread its share of `reads` loads through a random index list, with a
// few multiply-adds per load, as the pair loop reads its partners' data from the caches.
double cache_bound(int threads, const std::vector<double>& table, const std::vector<std::uint32_t>& index, long reads) {
  double sink = 0;
  const long n = static_cast<long>(index.size());
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(threads) reduction(+ : sink)
  {
    const long mine = reads / omp_get_num_threads();
    const long offset = static_cast<long>(omp_get_thread_num()) * (n / 2);
    double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (long k = 0; k < mine; k += 8)
      for (int l = 0; l < 8; ++l) {
        const double v = table[index[static_cast<std::size_t>((offset + k + l) % n)]];
        acc[l] = acc[l] * 0.999 + v * v;
      }
    for (double a : acc) sink += a;
  }
  const double s = seconds_since(t0);
  if (!(sink > 0)) std::printf("unexpected sum\n");
  return static_cast<double>(reads) / s;  // loads per second
}

}  // namespace

int main(int argc, char** argv) {
  const int repetitions = argc > 1 ? std::max(1, std::atoi(argv[1])) : 7;
  const long steps = 4000000;
  const std::size_t n = std::size_t{1} << 24;
  std::vector<double> a(n), b(n), c(n);
#pragma omp parallel for num_threads(2) schedule(static)  // first touch by both threads, as the runs use them
  for (long i = 0; i < static_cast<long>(n); ++i) a[i] = 1.0, b[i] = 2.0, c[i] = 0.0;
  std::vector<double> table(std::size_t{1} << 20);
  std::vector<std::uint32_t> index(std::size_t{1} << 22);
  std::uint64_t state = 88172645463325252ull;  // xorshift: a fixed random index list
  for (std::size_t k = 0; k < table.size(); ++k) table[k] = 1.0 + 1e-6 * static_cast<double>(k);
  for (auto& i : index) {
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    i = static_cast<std::uint32_t>(state % table.size());
  }
  const long reads = 1L << 25;
  double compute[3] = {0, 0, 0}, stream[3] = {0, 0, 0}, cache[3] = {0, 0, 0};
  for (int repeat = 0; repeat < repetitions; ++repeat)
    for (int threads : {1, 2}) {  // alternating, so that a change of the machine's load hits both
      compute[threads] = std::max(compute[threads], compute_bound(threads, steps));
      stream[threads] = std::max(stream[threads], bandwidth_bound(threads, a, b, c));
      cache[threads] = std::max(cache[threads], cache_bound(threads, table, index, reads));
    }
  std::printf("compute-bound: 1 thread %.3e updates/s, 2 threads %.3e, speed-up %.2f\n", compute[1], compute[2],
              compute[2] / compute[1]);
  std::printf("bandwidth-bound: 1 thread %.1f GB/s, 2 threads %.1f GB/s, speed-up %.2f\n", stream[1] / 1e9,
              stream[2] / 1e9, stream[2] / stream[1]);
  std::printf("cache-bound: 1 thread %.3e loads/s, 2 threads %.3e, speed-up %.2f\n", cache[1], cache[2],
              cache[2] / cache[1]);
  return c[n / 2] == 5.0 ? 0 : 1;
}
