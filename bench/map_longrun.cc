// Long run of the temporal map on a stream it cannot learn: random events
// over 10 symbols (consecutive events differ), one a second (+-5 %). The map
// must stay bounded and its cost per event flat.
//
// Two runs, each in a child process of its own so that one run's heap does
// not count in the other's resident memory: mapping.max_receptors and
// mapping.max_edges at their defaults, and both 10x larger. The stream is
// cut into 10 blocks; after each block the program prints a row of a
// markdown table: receptors, internal edges, the counters (receptors
// removed, evictions, merges), VmRSS from /proc/self/status and the cost per
// event of the block: wall time (steady_clock) and, less sensitive to other
// processes on a shared machine, the process's CPU time. At the end of each
// run it prints the cost of the last block over the second (the first one
// includes the growth) and the resident memory at the end over that after
// the first block: ratios measured in the same run.
//
// Usage: map_longrun [--events N]   (default 1000000; at least 10)

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "mapping/temporal_map.h"

namespace {

using ratem::Time;
using ratem::mapping::EventId;
using ratem::mapping::MappingOptions;
using ratem::mapping::TemporalMap;

constexpr int kBlocks = 10;
constexpr EventId kSymbols = 10;

// Resident memory of this process in kB, 0 if unknown.
long ResidentKb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0)
      return std::strtol(line.c_str() + 6, nullptr, 10);
  }
  return 0;
}

// CPU time of this process in ns.
double CpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

double Uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

void Run(const char* label, const MappingOptions& options, long events) {
  TemporalMap map(options, {});
  std::mt19937_64 rng(1);
  const long block = events / kBlocks;
  std::printf("#### %s: max_receptors %d, max_edges %d\n\n", label, options.max_receptors,
              options.max_edges);
  std::printf(
      "| events | receptors | internal edges | receptors removed | evictions | merges | VmRSS kB "
      "| ns/event in block | CPU ns/event in block |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  std::vector<double> cost(kBlocks, 0.0);
  std::vector<double> cpu(kBlocks, 0.0);
  std::vector<long> rss(kBlocks, 0);
  EventId symbol = 0;
  Time t = 0.0;
  std::uint64_t sink = 0;
  for (int b = 0; b < kBlocks; ++b) {
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = CpuNs();
    for (long k = 0; k < block; ++k) {
      // A random symbol other than the last one.
      symbol = (symbol + 1 + static_cast<EventId>(rng() % (kSymbols - 1))) % kSymbols;
      t += 1.0 + 0.05 * (2.0 * Uniform(rng) - 1.0);
      sink += map.OnEvent(symbol, t).winner;
    }
    const auto end = std::chrono::steady_clock::now();
    const double cpu_end = CpuNs();
    cost[static_cast<std::size_t>(b)] =
        std::chrono::duration<double, std::nano>(end - start).count() / static_cast<double>(block);
    cpu[static_cast<std::size_t>(b)] = (cpu_end - cpu_start) / static_cast<double>(block);
    rss[static_cast<std::size_t>(b)] = ResidentKb();
    const auto& c = map.counters();
    std::printf("| %ld | %zu | %zu | %llu | %llu | %llu | %ld | %.0f | %.0f |\n", (b + 1) * block,
                map.receptor_count(), map.internal_edge_count(),
                static_cast<unsigned long long>(c.receptors_removed),
                static_cast<unsigned long long>(c.evictions),
                static_cast<unsigned long long>(c.merges), rss[static_cast<std::size_t>(b)],
                cost[static_cast<std::size_t>(b)], cpu[static_cast<std::size_t>(b)]);
    std::fflush(stdout);
  }
  std::printf(
      "\n%s: cost(last block) / cost(second block) = %.3f (CPU time: %.3f); RSS(end) / "
      "RSS(after first block) = %.3f\n\n",
      label, cost[kBlocks - 1] / cost[1], cpu[kBlocks - 1] / cpu[1],
      rss[0] > 0 ? static_cast<double>(rss[kBlocks - 1]) / static_cast<double>(rss[0]) : 0.0);
  // Keeps the results alive for the optimiser; never true in practice.
  if (sink == 1)
    std::printf(" ");
  std::fflush(stdout);
}

// Runs `Run` in a child process; returns false if it failed.
bool RunInChild(const char* label, const MappingOptions& options, long events) {
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) {
    std::perror("fork");
    return false;
  }
  if (pid == 0) {
    Run(label, options, events);
    std::fflush(stdout);
    _exit(0);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid)
    return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  long events = 1000000;
  for (int i = 1; i < argc; ++i) {
    const char* value = nullptr;
    if (std::strcmp(argv[i], "--events") == 0 && i + 1 < argc)
      value = argv[++i];
    else if (std::strncmp(argv[i], "--events=", 9) == 0)
      value = argv[i] + 9;
    char* end = nullptr;
    const long n = value ? std::strtol(value, &end, 10) : 0;
    if (!value || *end != '\0' || n < kBlocks) {
      std::fprintf(stderr, "usage: %s [--events N]   (N >= %d, default 1000000)\n", argv[0],
                   kBlocks);
      return 2;
    }
    events = n;
  }
  std::printf("### Long run: %ld random events over %lld symbols, %d blocks of %ld\n\n", events,
              static_cast<long long>(kSymbols), kBlocks, events / kBlocks);
  const MappingOptions defaults;
  MappingOptions large = defaults;
  large.max_receptors = 10 * defaults.max_receptors;
  large.max_edges = 10 * defaults.max_edges;
  bool ok = RunInChild("default budget", defaults, events);
  ok = RunInChild("budget x10", large, events) && ok;
  return ok ? 0 : 1;
}
