// Clustering cost per sample, partial ordering against exact search, at
// 100 / 1 000 / 10 000 cells and 24 / 180 / 361 dimensions.
//
// network: cells on a grid, 0.8 p apart, over a flat torus that a random
//          rotation embeds in `dim` dimensions; each cell has edges to its four
//          grid neighbours, so that every cell reaches the winner.
// stream:  a point going slowly (0.05 p per sample) round a closed path that
//          winds 3 x 2 times over the torus, with noise of 0.05 p; it stays
//          near existing cells, so the cell count stays near `cells`.
//
// Counters per sample: scanned (distances computed), inserted, deleted, events.
//
// BM_FrontEnd: the front end's cost per scan (docs/design.md 3c), each kind on
// the same 64 scans of 180 beams, every beam within feature_range (for pairs
// the worst case: 60 points, 1 770 segments).

#include <benchmark/benchmark.h>

#include <Eigen/QR>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <random>
#include <vector>

#include "clustering/front_end.h"
#include "clustering/sensor_clustering.h"

namespace ratem::clustering {
namespace {

constexpr double kSpacing = 0.8;
constexpr double kSpeed = 0.05;
constexpr double kNoise = 0.05;

struct Workload {
  ClusteringState network;
  std::vector<Eigen::VectorXd> path;
};

// The largest divisor of n that is at most sqrt(n).
int GridRows(int n) {
  int rows = static_cast<int>(std::sqrt(static_cast<double>(n)));
  while (n % rows != 0) {
    --rows;
  }
  return rows;
}

Workload MakeWorkload(int cells, int dim) {
  std::mt19937 random(1);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::MatrixXd basis = Eigen::MatrixXd::NullaryExpr(dim, 4, [&] { return gauss(random); });
  const Eigen::MatrixXd rotation = Eigen::HouseholderQR<Eigen::MatrixXd>(basis).householderQ() *
                                   Eigen::MatrixXd::Identity(dim, 4);
  const int rows = GridRows(cells);
  const int columns = cells / rows;
  const double length_u = rows * kSpacing;
  const double length_v = columns * kSpacing;
  const double radius_u = length_u / (2.0 * std::numbers::pi);
  const double radius_v = length_v / (2.0 * std::numbers::pi);
  const auto embed = [&](double u, double v) {
    const Eigen::Vector4d flat(radius_u * std::cos(u / radius_u), radius_u * std::sin(u / radius_u),
                               radius_v * std::cos(v / radius_v),
                               radius_v * std::sin(v / radius_v));
    return Eigen::VectorXd(rotation * flat);
  };

  Workload workload;
  const auto id = [&](int row, int column) {
    return static_cast<CellId>(((row + rows) % rows) * columns + (column + columns) % columns);
  };
  for (int row = 0; row < rows; ++row) {
    for (int column = 0; column < columns; ++column) {
      workload.network.cells.push_back(
          CellState{id(row, column), embed(row * kSpacing, column * kSpacing), 0.1});
      for (const CellId to :
           {id(row + 1, column), id(row - 1, column), id(row, column + 1), id(row, column - 1)}) {
        if (to != id(row, column)) {
          workload.network.edges.push_back(EdgeState{id(row, column), to, 1.0});
        }
      }
    }
  }
  workload.network.next_id = static_cast<CellId>(cells);

  const double length = std::hypot(3.0 * length_u, 2.0 * length_v);
  const auto samples = static_cast<std::size_t>(length / kSpeed);
  const double noise = kNoise / std::sqrt(static_cast<double>(dim));
  for (std::size_t k = 0; k < samples; ++k) {
    const double tau = static_cast<double>(k) / static_cast<double>(samples);
    Eigen::VectorXd x = embed(3.0 * length_u * tau + 0.3 * kSpacing, 2.0 * length_v * tau);
    for (Eigen::Index d = 0; d < x.size(); ++d) {
      x[d] += noise * gauss(random);
    }
    workload.path.push_back(std::move(x));
  }

  const Eigen::VectorXd& start = workload.path.front();
  std::vector<CellState>& network = workload.network.cells;
  std::stable_sort(network.begin(), network.end(), [&](const CellState& a, const CellState& b) {
    return (a.representative - start).squaredNorm() < (b.representative - start).squaredNorm();
  });
  workload.network.winner = network.front().id;
  return workload;
}

void BM_Observe(benchmark::State& state, Search search) {
  const Workload workload =
      MakeWorkload(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  ClusteringOptions options;
  options.search = search;
  SensorClustering clustering(options, workload.network);
  std::size_t k = 0;
  double scanned = 0.0;
  double inserted = 0.0;
  double deleted = 0.0;
  double events = 0.0;
  for (auto _ : state) {
    const Observation observation = clustering.Observe(workload.path[k]);
    benchmark::DoNotOptimize(observation);
    if (++k == workload.path.size()) {
      k = 0;
    }
    scanned += static_cast<double>(observation.scanned);
    inserted += observation.inserted ? 1.0 : 0.0;
    deleted += static_cast<double>(observation.deleted);
    events += observation.event ? 1.0 : 0.0;
  }
  using benchmark::Counter;
  state.counters["scanned"] = Counter(scanned, Counter::kAvgIterations);
  state.counters["inserted"] = Counter(inserted, Counter::kAvgIterations);
  state.counters["deleted"] = Counter(deleted, Counter::kAvgIterations);
  state.counters["events"] = Counter(events, Counter::kAvgIterations);
  state.counters["cells"] = static_cast<double>(clustering.cell_count());
  // Untimed: on the next 200 samples, how often the winner is the exact nearest cell.
  double agree = 0.0;
  for (int i = 0; i < 200; ++i) {
    const std::optional<CellId> exact = clustering.NearestExact(workload.path[k]);
    agree += clustering.Observe(workload.path[k]).winner == exact ? 1.0 : 0.0;
    if (++k == workload.path.size()) {
      k = 0;
    }
  }
  state.counters["agree"] = agree / 200.0;
}

void Sizes(benchmark::internal::Benchmark* benchmark) {
  benchmark->ArgNames({"cells", "dim"});
  for (const int cells : {100, 1000, 10000}) {
    for (const int dim : {24, 180, 361}) {
      benchmark->Args({cells, dim});
    }
  }
  benchmark->Unit(benchmark::kMicrosecond);
}

void BM_FrontEnd(benchmark::State& state, Features kind) {
  ClusteringOptions options;
  options.features = kind;
  FrontEnd front_end(options);
  std::mt19937 random(1);
  std::uniform_real_distribution<double> range(0.5, 0.95 * options.feature_range);
  std::vector<Eigen::VectorXd> scans(64, Eigen::VectorXd(180));
  for (Eigen::VectorXd& scan : scans) {
    for (Eigen::Index i = 0; i < scan.size(); ++i)
      scan(i) = range(random);
  }
  Eigen::VectorXd out;
  std::size_t k = 0;
  for (auto _ : state) {
    front_end.Apply(scans[k], nullptr, &out);
    benchmark::DoNotOptimize(out.data());
    k = (k + 1) % scans.size();
  }
}

BENCHMARK_CAPTURE(BM_FrontEnd, raw, Features::kRaw)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FrontEnd, sorted, Features::kSorted)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FrontEnd, histogram, Features::kHistogram)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FrontEnd, fft, Features::kFft)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FrontEnd, pairs, Features::kPairs)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FrontEnd, signed_pairs, Features::kSignedPairs)->Unit(benchmark::kMicrosecond);

BENCHMARK_CAPTURE(BM_Observe, partial, Search::kPartial)->Apply(Sizes);
BENCHMARK_CAPTURE(BM_Observe, exact, Search::kExact)->Apply(Sizes);

}  // namespace
}  // namespace ratem::clustering
