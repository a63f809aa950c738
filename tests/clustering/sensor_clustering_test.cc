#include "clustering/sensor_clustering.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "clustering/clustering_options.h"
#include "common/options_error.h"

namespace ratem::clustering {
namespace {

Eigen::VectorXd Vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (const double value : values) {
    v[i++] = value;
  }
  return v;
}

// Neighbour ranks barely move cells, so that cells stay where their samples are.
ClusteringOptions LocalOptions() {
  ClusteringOptions options;
  options.lambda = 0.05;
  return options;
}

void ExpectSameState(const ClusteringState& a, const ClusteringState& b) {
  ASSERT_EQ(a.cells.size(), b.cells.size());
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    EXPECT_EQ(a.cells[i].id, b.cells[i].id) << "cell " << i;
    EXPECT_EQ(a.cells[i].representative, b.cells[i].representative) << "cell " << i;
    EXPECT_EQ(a.cells[i].alpha, b.cells[i].alpha) << "cell " << i;
  }
  ASSERT_EQ(a.edges.size(), b.edges.size());
  for (std::size_t i = 0; i < a.edges.size(); ++i) {
    EXPECT_EQ(a.edges[i].from, b.edges[i].from) << "edge " << i;
    EXPECT_EQ(a.edges[i].to, b.edges[i].to) << "edge " << i;
    EXPECT_EQ(a.edges[i].weight, b.edges[i].weight) << "edge " << i;
  }
  EXPECT_EQ(a.winner, b.winner);
  EXPECT_EQ(a.next_id, b.next_id);
}

// `scanned` too when `same_scan`: with kPartial, how many cells a sample
// scans depends on the bounds the earlier samples left, which an exported
// state does not carry.
void ExpectSameObservation(const Observation& a, const Observation& b, int step,
                           bool same_scan = true) {
  EXPECT_EQ(a.winner, b.winner) << "step " << step;
  EXPECT_EQ(a.event, b.event) << "step " << step;
  EXPECT_EQ(a.inserted, b.inserted) << "step " << step;
  if (same_scan) {
    EXPECT_EQ(a.scanned, b.scanned) << "step " << step;
  }
  EXPECT_EQ(a.deleted, b.deleted) << "step " << step;
  EXPECT_EQ(a.deleted_ids, b.deleted_ids) << "step " << step;
}

// Cells of `state` from which no directed path leads to the winner.
std::set<CellId> CellsNotReachingWinner(const ClusteringState& state) {
  std::map<CellId, std::vector<CellId>> sources;
  for (const EdgeState& edge : state.edges) {
    sources[edge.to].push_back(edge.from);
  }
  std::set<CellId> reached;
  std::vector<CellId> stack;
  if (state.winner) {
    reached.insert(*state.winner);
    stack.push_back(*state.winner);
  }
  while (!stack.empty()) {
    const CellId cell = stack.back();
    stack.pop_back();
    for (const CellId source : sources[cell]) {
      if (reached.insert(source).second) {
        stack.push_back(source);
      }
    }
  }
  std::set<CellId> stranded;
  for (const CellState& cell : state.cells) {
    if (!reached.contains(cell.id)) {
      stranded.insert(cell.id);
    }
  }
  return stranded;
}

// Noisy dwells at four places in turn in four dimensions, with an excursion to
// a new far place every second round, so that cells are inserted, edges decay
// and the cells of old excursions are deleted.
std::vector<Eigen::VectorXd> ExcursionStream(int samples, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::uniform_real_distribution<double> far(20.0, 60.0);
  std::vector<Eigen::VectorXd> places;
  for (int place = 0; place < 4; ++place) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(4);
    x[place] = 5.0;
    places.push_back(x);
  }
  std::vector<Eigen::VectorXd> stream;
  const auto dwell = [&](const Eigen::VectorXd& place, int count) {
    for (int k = 0; k < count && static_cast<int>(stream.size()) < samples; ++k) {
      Eigen::VectorXd x = place;
      for (Eigen::Index d = 0; d < x.size(); ++d) {
        x[d] += noise(random);
      }
      stream.push_back(x);
    }
  };
  for (int round = 0; static_cast<int>(stream.size()) < samples; ++round) {
    for (const Eigen::VectorXd& place : places) {
      dwell(place, 5);
    }
    if (round % 2 == 1) {
      Eigen::VectorXd excursion(4);
      for (Eigen::Index d = 0; d < excursion.size(); ++d) {
        excursion[d] = far(random);
      }
      dwell(excursion, 2);
    }
  }
  return stream;
}

ClusteringOptions FastForgettingOptions(Search search) {
  ClusteringOptions options;
  options.h_edge = 2.0;
  options.t_edge = 0.3;
  options.search = search;
  return options;
}

TEST(SensorClusteringTest, FirstSampleMakesTheFirstCellAndEmitsAnEvent) {
  ClusteringOptions options;
  SensorClustering clustering(options);
  EXPECT_EQ(clustering.dimension(), 0u);
  EXPECT_FALSE(clustering.winner());

  const Observation first = clustering.Observe(Vec({1.0, 2.0, 3.0}));
  EXPECT_TRUE(first.inserted);
  ASSERT_TRUE(first.event);
  EXPECT_EQ(*first.event, first.winner);
  EXPECT_EQ(first.scanned, 0u);
  EXPECT_EQ(first.deleted, 0u);
  EXPECT_EQ(clustering.cell_count(), 1u);
  EXPECT_EQ(clustering.edge_count(), 0u);
  EXPECT_EQ(clustering.dimension(), 3u);
  EXPECT_EQ(clustering.winner(), first.winner);
  EXPECT_EQ(clustering.representative(first.winner), Vec({1.0, 2.0, 3.0}));
  EXPECT_EQ(clustering.alpha(first.winner), options.alpha0);
}

TEST(SensorClusteringTest, FarSampleInsertsANewCellAndNearSampleAdaptsTheClosest) {
  ClusteringOptions options;
  SensorClustering clustering(options);
  const CellId a = clustering.Observe(Vec({0.0, 0.0})).winner;

  const Observation near = clustering.Observe(Vec({0.5, 0.0}));
  EXPECT_FALSE(near.inserted);
  EXPECT_EQ(near.winner, a);
  EXPECT_EQ(clustering.cell_count(), 1u);
  EXPECT_NEAR(clustering.representative(a)[0], options.alpha0 * 0.5, 1e-15);
  const double alpha_a = options.alpha0 * std::exp2(-1.0 / options.h_alpha);
  EXPECT_NEAR(clustering.alpha(a), alpha_a, 1e-15);

  const Observation far = clustering.Observe(Vec({0.0, 1.01}));
  EXPECT_TRUE(far.inserted);
  EXPECT_NE(far.winner, a);
  ASSERT_TRUE(far.event);
  EXPECT_EQ(*far.event, far.winner);
  EXPECT_EQ(clustering.cell_count(), 2u);
  EXPECT_EQ(clustering.representative(far.winner), Vec({0.0, 1.01}));
  EXPECT_EQ(clustering.alpha(far.winner), options.alpha0);
  EXPECT_EQ(clustering.edge_weight(a, far.winner), 1.0);
  EXPECT_FALSE(clustering.edge_weight(far.winner, a));
  const double boosted = alpha_a + (options.alpha0 - alpha_a) * std::exp(-1.0 / 4.0);
  EXPECT_NEAR(clustering.alpha(a), boosted, 1e-15);
}

// A one-dimensional network whose cells are in the given order, the first one the winner.
ClusteringState LineState(const std::vector<double>& positions) {
  ClusteringState state;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    state.cells.push_back(CellState{i, Vec({positions[i]}), 0.1});
  }
  state.winner = 0;
  state.next_id = positions.size();
  return state;
}

std::vector<CellId> Order(const SensorClustering& clustering) {
  std::vector<CellId> order;
  for (const CellState& cell : clustering.ExportState().cells) {
    order.push_back(cell.id);
  }
  return order;
}

TEST(SensorClusteringTest, PartialSearchRanksTheNearestCellsAndAdaptsThemByRank) {
  const std::vector<double> positions = {10.0, 0.4, -0.3, 1.2, 0.1, 20.0};
  SensorClustering clustering(ClusteringOptions(), LineState(positions));
  const Observation observation = clustering.Observe(Vec({0.0}));
  EXPECT_EQ(observation.scanned, 6u) << "an imported state has no bounds yet";
  EXPECT_FALSE(observation.inserted);
  EXPECT_EQ(observation.winner, 4u);
  EXPECT_EQ(Order(clustering), (std::vector<CellId>{4, 2, 1, 3, 0, 5}));

  // The three closest cells (m = 3, the third within p * epsilon) are ranked.
  const double keep = 1.0 - std::exp2(-1.0 / 100.0);
  const std::vector<std::pair<CellId, int>> ranks = {{4, 0}, {2, 1}, {1, 2}};
  for (const auto& [id, rank] : ranks) {
    const double weight = std::exp(-rank);
    EXPECT_NEAR(clustering.representative(id)[0], positions[id] * (1.0 - weight * 0.1), 1e-12)
        << "cell " << id;
    EXPECT_NEAR(clustering.alpha(id), 0.1 * (1.0 - weight * keep), 1e-12) << "cell " << id;
  }
  for (const CellId id : {CellId{0}, CellId{3}, CellId{5}}) {
    EXPECT_EQ(clustering.representative(id)[0], positions[id]) << "cell " << id;
    EXPECT_EQ(clustering.alpha(id), 0.1) << "cell " << id;
  }
}

TEST(SensorClusteringTest, PartialSearchScansOnlyCellsTheTriangleInequalityCannotRuleOut) {
  SensorClustering clustering(ClusteringOptions(), LineState({10.0, 0.4, -0.3, 1.2, 0.1, 20.0}));
  clustering.Observe(Vec({0.0}));
  // The sample moved 0.05: cell 3, 1.2 from the last one, is at least 1.15
  // away, farther than the third closest scanned (cell 1, 0.35); so are
  // cells 0 and 5.
  const Observation near = clustering.Observe(Vec({0.05}));
  EXPECT_EQ(near.scanned, 3u);
  EXPECT_EQ(near.winner, 4u);
  EXPECT_EQ(Order(clustering), (std::vector<CellId>{4, 2, 1, 3, 0, 5}));
  // Moved 1.0 in all: cell 3 may be closer than cell 2 now. It is.
  const Observation farther = clustering.Observe(Vec({1.0}));
  EXPECT_EQ(farther.scanned, 4u);
  EXPECT_EQ(farther.winner, 3u);
  EXPECT_EQ(clustering.NearestExact(Vec({1.0})), 3u);
  EXPECT_EQ(Order(clustering), (std::vector<CellId>{3, 1, 4, 2, 0, 5}));
}

TEST(SensorClusteringTest, PartialSearchScansANewCellFirst) {
  SensorClustering clustering(ClusteringOptions(), LineState({-1.3, 1.3, 1.4, 10.0, 20.0}));
  const Observation inserted = clustering.Observe(Vec({0.0}));
  EXPECT_TRUE(inserted.inserted);
  EXPECT_EQ(inserted.scanned, 5u) << "a sample beyond p of every cell ranks every cell";
  EXPECT_EQ(inserted.winner, 5u);
  // The new cell is at the sample: the next one there scans it and the two
  // cells 1.3 away, and knows that the others are at least 1.4 away.
  const Observation again = clustering.Observe(Vec({0.0}));
  EXPECT_FALSE(again.inserted);
  EXPECT_EQ(again.winner, 5u);
  EXPECT_EQ(again.scanned, 3u);
  EXPECT_EQ(Order(clustering), (std::vector<CellId>{5, 0, 1, 2, 3, 4}));
}

TEST(SensorClusteringTest, PartialSearchRanksEveryCellWhenFewerThanNeighboursLieWithinPEpsilon) {
  const std::vector<double> positions = {1.2, 1.9, 1.4, 0.5, 0.9};
  SensorClustering clustering(ClusteringOptions(), LineState(positions));
  clustering.Observe(Vec({0.0}));
  // At -0.5 only cells 3 (1.0) and 4 (1.4) lie within p * epsilon: like the
  // paper's scan, which would not stop, every cell is ranked and adapted.
  const Observation observation = clustering.Observe(Vec({-0.5}));
  EXPECT_FALSE(observation.inserted) << "cell 3 lies within p";
  EXPECT_EQ(observation.winner, 3u);
  EXPECT_EQ(observation.scanned, 5u);
  EXPECT_EQ(Order(clustering), (std::vector<CellId>{3, 4, 0, 2, 1}));
  EXPECT_NE(clustering.representative(1)[0], positions[1]) << "the farthest, rank 4, moved";
}

TEST(SensorClusteringTest, ExactSearchSortsEveryCell) {
  ClusteringOptions options;
  options.search = Search::kExact;
  SensorClustering clustering(options, LineState({10.0, 0.4, -0.3, 1.2, 0.1, 20.0}));
  const Observation observation = clustering.Observe(Vec({0.0}));
  EXPECT_EQ(observation.scanned, 6u);
  EXPECT_EQ(observation.winner, 4u);
  EXPECT_EQ(Order(clustering), (std::vector<CellId>{4, 2, 1, 3, 0, 5}));
  EXPECT_EQ(clustering.NearestExact(Vec({15.1})), 5u);
}

TEST(SensorClusteringTest, WinnerAlphaHalvesInHAlphaSteps) {
  ClusteringOptions options;
  options.h_alpha = 100.0;
  SensorClustering clustering(options);
  const Eigen::VectorXd sample = Vec({0.3, -0.2, 4.0});
  const CellId cell = clustering.Observe(sample).winner;
  for (int step = 1; step <= 100; ++step) {
    EXPECT_EQ(clustering.Observe(sample).winner, cell);
    if (step == 50) {
      EXPECT_NEAR(clustering.alpha(cell), options.alpha0 / std::sqrt(2.0), 1e-12);
    }
  }
  EXPECT_NEAR(clustering.alpha(cell), options.alpha0 / 2.0, 1e-12);
  EXPECT_EQ(clustering.representative(cell), sample);
}

// Cell 0 at p0 with edges to cell 1 (p1) and cell 2 (p2); cells 1 and 2 lead back to cell 0.
struct TwoEdgeScene {
  Eigen::VectorXd p0 = Vec({0.0, 0.0});
  Eigen::VectorXd p1 = Vec({10.0, 0.0});
  Eigen::VectorXd p2 = Vec({0.0, 10.0});
  SensorClustering clustering{LocalOptions()};

  TwoEdgeScene() {
    for (const Eigen::VectorXd* p : {&p0, &p1, &p0, &p2, &p0}) {
      clustering.Observe(*p);
    }
  }
};

TEST(SensorClusteringTest, UntakenEdgeHalvesAfterHEdgeTimesNEdgeDeparturesAndThenVanishes) {
  TwoEdgeScene scene;
  SensorClustering& clustering = scene.clustering;
  ASSERT_EQ(clustering.cell_count(), 3u);
  ASSERT_EQ(clustering.edge_weight(0, 2), 1.0);
  const double h_edge = clustering.options().h_edge;
  const int n_edges = 2;
  const int halving = static_cast<int>(h_edge) * n_edges;
  const int vanishing =
      static_cast<int>(std::floor(halving * std::log2(1.0 / clustering.options().t_edge))) + 1;

  for (int departure = 1; departure <= vanishing; ++departure) {
    const Observation to_1 = clustering.Observe(scene.p1);
    ASSERT_EQ(to_1.winner, 1u);
    EXPECT_EQ(clustering.edge_weight(0, 1), 1.0);
    if (departure == halving) {
      ASSERT_TRUE(clustering.edge_weight(0, 2));
      EXPECT_NEAR(*clustering.edge_weight(0, 2), 0.5, 1e-12);
    }
    if (departure < vanishing) {
      ASSERT_TRUE(clustering.edge_weight(0, 2)) << "departure " << departure;
      EXPECT_GE(*clustering.edge_weight(0, 2), clustering.options().t_edge);
      EXPECT_EQ(to_1.deleted, 0u);
    } else {
      EXPECT_FALSE(clustering.edge_weight(0, 2));
      EXPECT_EQ(to_1.deleted, 1u);
      EXPECT_FALSE(clustering.HasCell(2));
    }
    ASSERT_EQ(clustering.Observe(scene.p0).winner, 0u);
  }
  EXPECT_EQ(clustering.cell_count(), 2u);
  EXPECT_EQ(clustering.edge_count(), 2u);
  EXPECT_EQ(clustering.edge_weight(1, 0), 1.0);
}

TEST(SensorClusteringTest, IdsAreNeverReusedAfterDeletion) {
  TwoEdgeScene scene;
  SensorClustering& clustering = scene.clustering;
  for (int round = 0; round < 1000 && clustering.HasCell(2); ++round) {
    clustering.Observe(scene.p1);
    clustering.Observe(scene.p0);
  }
  ASSERT_FALSE(clustering.HasCell(2));
  const Observation fresh = clustering.Observe(Vec({-10.0, 0.0}));
  EXPECT_TRUE(fresh.inserted);
  EXPECT_EQ(fresh.winner, 3u);
  EXPECT_EQ(clustering.ExportState().next_id, 4u);
  EXPECT_EQ(clustering.cell_count(), 3u);
}

TEST(SensorClusteringTest, CellThatCanNoLongerReachTheWinnerIsDeletedAfterAnEdgeRemoval) {
  ClusteringState state;
  const auto cell = [&](CellId id, double x, double y) {
    state.cells.push_back(CellState{id, Vec({x, y}), 0.1});
  };
  cell(1, 10.0, 0.0);   // B, the winner
  cell(0, 0.0, 0.0);    // A
  cell(2, 0.0, 10.0);   // C
  cell(3, 10.0, 10.0);  // D, reaches only E
  cell(4, 20.0, 20.0);  // E, reaches only D
  state.edges = {{0, 1, 1.0}, {0, 2, 0.0505}, {1, 0, 1.0}, {2, 0, 1.0},
                 {1, 3, 1.0}, {3, 4, 1.0},    {4, 3, 1.0}};
  state.winner = 1;
  state.next_id = 5;
  SensorClustering clustering(LocalOptions(), state);

  const Observation to_a = clustering.Observe(Vec({0.0, 0.0}));
  ASSERT_EQ(to_a.winner, 0u);
  EXPECT_EQ(to_a.deleted, 0u) << "no edge was removed, so nothing is deleted";
  EXPECT_EQ(clustering.cell_count(), 5u);

  const Observation to_b = clustering.Observe(Vec({10.0, 0.0}));
  ASSERT_EQ(to_b.winner, 1u);
  EXPECT_FALSE(clustering.edge_weight(0, 2));
  EXPECT_EQ(to_b.deleted, 3u);
  EXPECT_TRUE(clustering.HasCell(0));
  EXPECT_TRUE(clustering.HasCell(1));
  EXPECT_FALSE(clustering.HasCell(2)) << "C lost its only incoming edge";
  EXPECT_FALSE(clustering.HasCell(3)) << "D cannot reach the winner";
  EXPECT_FALSE(clustering.HasCell(4)) << "E cannot reach the winner";
  EXPECT_EQ(clustering.edge_count(), 2u);
  EXPECT_EQ(clustering.ExportState().edges.size(), 2u);
  EXPECT_TRUE(CellsNotReachingWinner(clustering.ExportState()).empty());
}

TEST(SensorClusteringTest, WinnerAndJustInsertedCellAreNeverDeleted) {
  ClusteringState state;
  state.cells = {{0, Vec({0.0, 0.0}), 0.1}, {1, Vec({0.0, 10.0}), 0.1}};
  state.edges = {{0, 1, 0.0505}};
  state.winner = 0;
  state.next_id = 2;
  SensorClustering clustering(LocalOptions(), state);

  const Observation far = clustering.Observe(Vec({50.0, 50.0}));
  EXPECT_TRUE(far.inserted);
  EXPECT_EQ(far.winner, 2u);
  EXPECT_EQ(far.deleted, 2u) << "the old winner had no incoming edge, its target lost its only one";
  EXPECT_EQ(clustering.cell_count(), 1u);
  EXPECT_TRUE(clustering.HasCell(2));
  EXPECT_EQ(clustering.winner(), 2u);
  EXPECT_EQ(clustering.edge_count(), 0u);

  const Observation again = clustering.Observe(Vec({50.0, 50.0}));
  EXPECT_EQ(again.winner, 2u);
  EXPECT_FALSE(again.event);
  EXPECT_EQ(clustering.cell_count(), 1u);
}

TEST(SensorClusteringTest, DeletionCascadesWithinTheStep) {
  ClusteringState state;
  state.cells = {{0, Vec({0.0, 0.0}), 0.1}, {1, Vec({0.0, 10.0}), 0.1}};
  state.edges = {{0, 1, 0.0505}, {1, 0, 1.0}};
  state.winner = 0;
  state.next_id = 2;
  SensorClustering clustering(LocalOptions(), state);

  // 0 -> 1 falls below t_E: cell 1 loses its only input (14); with it goes
  // 1 -> 0, the only input of cell 0, which is deleted in the same step
  // rather than at some later edge removal.
  const Observation far = clustering.Observe(Vec({50.0, 50.0}));
  EXPECT_EQ(far.deleted, 2u);
  EXPECT_EQ(far.deleted_ids, (std::vector<CellId>{1, 0}));
  EXPECT_FALSE(clustering.HasCell(1));
  EXPECT_FALSE(clustering.HasCell(0));
  EXPECT_TRUE(clustering.HasCell(2));
  EXPECT_EQ(clustering.edge_count(), 0u);
  EXPECT_EQ(clustering.removed_count(), 2u);
}

TEST(SensorClusteringTest, ACellThatLostItsOnlyPathToTheWinnerIsDeleted) {
  // The budget evicts cell 1; cell 3's only way out was 3 -> 1, so it can no
  // longer reach the winner (13) and goes in the same step, although it keeps
  // its input edge 2 -> 3. Cell 2 reaches the winner through 0.
  ClusteringOptions options = LocalOptions();
  options.max_cells = 16;
  ClusteringState state;
  for (CellId id = 0; id < 16; ++id)
    state.cells.push_back({id, Vec({100.0 * static_cast<double>(id), 0.0}), 0.1, 100 + id});
  state.cells[1].used = 1;  // won least recently
  state.edges = {{0, 1, 1.0}, {1, 0, 1.0}, {2, 3, 1.0}, {3, 1, 1.0}, {2, 0, 1.0}, {0, 2, 1.0}};
  for (CellId id = 4; id < 16; ++id) {
    state.edges.push_back({0, id, 1.0});
    state.edges.push_back({id, 0, 1.0});
  }
  state.winner = 0;
  state.next_id = 16;
  state.samples = 200;
  SensorClustering clustering(options, state);
  const Observation far = clustering.Observe(Vec({0.0, 5000.0}));
  ASSERT_TRUE(far.inserted);
  EXPECT_FALSE(clustering.HasCell(1));
  EXPECT_FALSE(clustering.HasCell(3)) << "its only way out led to an evicted cell";
  EXPECT_TRUE(clustering.HasCell(0));
  EXPECT_TRUE(clustering.HasCell(2));
  EXPECT_EQ(far.deleted, 2u);
  EXPECT_EQ(clustering.evicted_count(), 1u);
  EXPECT_EQ(clustering.removed_count(), 2u);
}

TEST(SensorClusteringTest, AlphaHasAFloor) {
  ClusteringOptions options = LocalOptions();
  options.h_alpha = 2.0;
  options.alpha_min = 0.01;
  SensorClustering clustering(options);
  for (int k = 0; k < 5000; ++k)
    clustering.Observe(Vec({0.0, 0.0}));
  EXPECT_DOUBLE_EQ(clustering.alpha(0), 0.01);
  // It still follows its samples.
  const Eigen::VectorXd before = clustering.representative(0);
  clustering.Observe(Vec({0.5, 0.0}));
  EXPECT_GT(clustering.representative(0)[0], before[0]);
  EXPECT_NEAR(clustering.representative(0)[0], 0.01 * 0.5, 1e-12);
}

TEST(SensorClusteringTest, TheCellBudgetEvictsTheCellThatWonLeastRecently) {
  ClusteringOptions options = LocalOptions();
  options.max_cells = 16;
  SensorClustering clustering(options);
  // Sixteen cells on a line, 10 apart, visited forward and back: every cell
  // has an input from each neighbour. Going back, 15 stopped winning first.
  for (int k = 0; k < 16; ++k)
    clustering.Observe(Vec({10.0 * k, 0.0}));
  for (int k = 14; k >= 0; --k)
    clustering.Observe(Vec({10.0 * k, 0.0}));
  ASSERT_EQ(clustering.cell_count(), 16u);
  ASSERT_EQ(clustering.winner(), 0u);
  const Observation far = clustering.Observe(Vec({1000.0, 0.0}));
  EXPECT_TRUE(far.inserted);
  EXPECT_EQ(far.deleted_ids, std::vector<CellId>{15});
  EXPECT_EQ(clustering.cell_count(), 16u);
  EXPECT_EQ(clustering.evicted_count(), 1u);
  EXPECT_TRUE(clustering.HasCell(14)) << "it keeps its input from 13";
  // Winning protects a cell: 14 wins again, so the next eviction takes 13.
  clustering.Observe(Vec({140.0, 0.0}));
  clustering.Observe(Vec({2000.0, 0.0}));
  EXPECT_TRUE(clustering.HasCell(14));
  EXPECT_FALSE(clustering.HasCell(13));
  EXPECT_LE(clustering.cell_count(), 16u);
  EXPECT_EQ(clustering.evicted_count(), 2u);
}

TEST(SensorClusteringTest, EventOnEachTransitionAndOnlyThen) {
  SensorClustering clustering(LocalOptions());
  const Eigen::VectorXd p0 = Vec({0.0, 0.0});
  const Eigen::VectorXd p1 = Vec({5.0, 0.0});
  const Eigen::VectorXd p2 = Vec({0.0, 5.0});
  const std::vector<const Eigen::VectorXd*> stream = {&p0, &p0, &p1, &p1, &p1, &p0, &p2, &p2, &p1};
  const std::vector<std::optional<CellId>> expected = {0, {}, 1, {}, {}, 0, 2, {}, 1};
  for (std::size_t k = 0; k < stream.size(); ++k) {
    const Observation observation = clustering.Observe(*stream[k]);
    EXPECT_EQ(observation.event, expected[k]) << "sample " << k;
    if (observation.event) {
      EXPECT_EQ(*observation.event, observation.winner);
    }
  }
}

TEST(SensorClusteringTest, BadSamplesThrowAndLeaveTheStateUnchanged) {
  SensorClustering empty{ClusteringOptions()};
  EXPECT_THROW(empty.Observe(Vec({std::nan(""), 1.0})), std::invalid_argument);
  EXPECT_THROW(empty.Observe(Eigen::VectorXd()), std::invalid_argument);
  EXPECT_EQ(empty.dimension(), 0u);
  EXPECT_EQ(empty.cell_count(), 0u);
  EXPECT_EQ(empty.ExportState().next_id, 0u);

  SensorClustering clustering{ClusteringOptions()};
  clustering.Observe(Vec({0.0, 0.0, 0.0}));
  clustering.Observe(Vec({3.0, 0.0, 0.0}));
  clustering.Observe(Vec({2.9, 0.1, 0.0}));
  const ClusteringState before = clustering.ExportState();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(clustering.Observe(Vec({0.0, 0.0})), std::invalid_argument);
  EXPECT_THROW(clustering.Observe(Vec({0.0, 0.0, 0.0, 0.0})), std::invalid_argument);
  EXPECT_THROW(clustering.Observe(Vec({0.0, std::nan(""), 0.0})), std::invalid_argument);
  EXPECT_THROW(clustering.Observe(Vec({0.0, 0.0, inf})), std::invalid_argument);
  EXPECT_THROW(clustering.NearestExact(Vec({0.0, 0.0})), std::invalid_argument);
  ExpectSameState(clustering.ExportState(), before);
  EXPECT_EQ(clustering.dimension(), 3u);

  SensorClustering reference(ClusteringOptions(), before);
  const Observation a = clustering.Observe(Vec({0.1, 0.0, 0.0}));
  const Observation b = reference.Observe(Vec({0.1, 0.0, 0.0}));
  ExpectSameObservation(a, b, 0);
}

TEST(SensorClusteringTest, UnknownIdsThrowOutOfRange) {
  SensorClustering clustering{ClusteringOptions()};
  clustering.Observe(Vec({0.0}));
  EXPECT_THROW(clustering.representative(7), std::out_of_range);
  EXPECT_THROW(clustering.alpha(7), std::out_of_range);
  EXPECT_FALSE(clustering.edge_weight(7, 0));
  EXPECT_FALSE(clustering.HasCell(7));
}

struct BadOption {
  std::string parameter;
  std::function<void(ClusteringOptions&)> set;
};

TEST(ClusteringOptionsTest, InvalidOptionsAreRejectedNamingTheParameter) {
  const double nan = std::nan("");
  const std::vector<BadOption> cases = {
      {"clustering.precision", [](ClusteringOptions& o) { o.precision = 0.0; }},
      {"clustering.precision", [](ClusteringOptions& o) { o.precision = -1.0; }},
      {"clustering.precision", [&](ClusteringOptions& o) { o.precision = nan; }},
      {"clustering.alpha0", [](ClusteringOptions& o) { o.alpha0 = 0.0; }},
      {"clustering.alpha0", [](ClusteringOptions& o) { o.alpha0 = 1.01; }},
      {"clustering.alpha0", [](ClusteringOptions& o) { o.alpha0 = -0.1; }},
      {"clustering.epsilon", [](ClusteringOptions& o) { o.epsilon = 0.99; }},
      {"clustering.neighbours", [](ClusteringOptions& o) { o.neighbours = 0; }},
      {"clustering.neighbours", [](ClusteringOptions& o) { o.neighbours = -2; }},
      {"clustering.h_alpha", [](ClusteringOptions& o) { o.h_alpha = 0.0; }},
      {"clustering.h_alpha", [](ClusteringOptions& o) { o.h_alpha = -5.0; }},
      {"clustering.h_edge", [](ClusteringOptions& o) { o.h_edge = 0.0; }},
      {"clustering.h_edge", [](ClusteringOptions& o) { o.h_edge = -1.0; }},
      {"clustering.t_edge", [](ClusteringOptions& o) { o.t_edge = 0.0; }},
      {"clustering.t_edge", [](ClusteringOptions& o) { o.t_edge = 1.0; }},
      {"clustering.t_edge", [](ClusteringOptions& o) { o.t_edge = 1.5; }},
      {"clustering.lambda", [](ClusteringOptions& o) { o.lambda = 0.0; }},
      {"clustering.lambda", [](ClusteringOptions& o) { o.lambda = -1.0; }},
      {"clustering.search", [](ClusteringOptions& o) { o.search = static_cast<Search>(7); }},
  };
  for (const BadOption& bad : cases) {
    ClusteringOptions options;
    bad.set(options);
    try {
      Validate(options);
      ADD_FAILURE() << bad.parameter << " was accepted";
    } catch (const OptionsError& error) {
      EXPECT_EQ(error.parameter(), bad.parameter);
      EXPECT_EQ(std::string(error.what()).rfind(bad.parameter + ": ", 0), 0u) << error.what();
    }
    EXPECT_THROW(SensorClustering{options}, OptionsError) << bad.parameter;
  }
}

TEST(ClusteringOptionsTest, DefaultsAndBoundaryValuesAreAccepted) {
  EXPECT_NO_THROW(Validate(ClusteringOptions()));
  ClusteringOptions options;
  options.alpha0 = 1.0;
  options.epsilon = 1.0;
  options.neighbours = 1;
  options.search = Search::kExact;
  EXPECT_NO_THROW(Validate(options));
}

TEST(ClusteringOptionsTest, SearchNamesRoundTrip) {
  for (const Search search : {Search::kPartial, Search::kExact}) {
    EXPECT_EQ(ParseName<Search>(NameOf(search)), search);
  }
  EXPECT_EQ(std::string(NameOf(Search::kPartial)), "partial");
  EXPECT_EQ(std::string(NameOf(Search::kExact)), "exact");
  EXPECT_FALSE(ParseName<Search>("Exact"));
  EXPECT_FALSE(ParseName<Search>(""));
}

TEST(SensorClusteringTest, InconsistentStatesAreRejected) {
  const auto valid = [] {
    ClusteringState state;
    state.cells = {{0, Vec({0.0, 0.0}), 0.1}, {1, Vec({5.0, 0.0}), 0.05}};
    state.edges = {{0, 1, 1.0}, {1, 0, 0.5}};
    state.winner = 1;
    state.next_id = 2;
    return state;
  };
  EXPECT_NO_THROW(SensorClustering(ClusteringOptions(), valid()));
  EXPECT_NO_THROW(SensorClustering(ClusteringOptions(), ClusteringState()));

  const std::vector<std::pair<std::string, std::function<void(ClusteringState&)>>> cases = {
      {"dimension", [](ClusteringState& s) { s.cells[1].representative = Vec({1.0}); }},
      {"zero dimension",
       [](ClusteringState& s) {
         s.cells[0].representative.resize(0);
         s.cells[1].representative.resize(0);
       }},
      {"non-finite", [](ClusteringState& s) { s.cells[0].representative[1] = std::nan(""); }},
      {"alpha", [](ClusteringState& s) { s.cells[0].alpha = 1.5; }},
      {"duplicate id", [](ClusteringState& s) { s.cells[1].id = 0; }},
      {"id >= next_id", [](ClusteringState& s) { s.next_id = 1; }},
      {"unknown edge source",
       [](ClusteringState& s) {
         s.edges.push_back({9, 0, 1.0});
       }},
      {"unknown edge target",
       [](ClusteringState& s) {
         s.edges.push_back({0, 9, 1.0});
       }},
      {"self edge",
       [](ClusteringState& s) {
         s.edges.push_back({0, 0, 1.0});
       }},
      {"duplicate edge",
       [](ClusteringState& s) {
         s.edges.push_back({0, 1, 0.7});
       }},
      {"weight", [](ClusteringState& s) { s.edges[0].weight = 0.0; }},
      {"no winner", [](ClusteringState& s) { s.winner.reset(); }},
      {"unknown winner", [](ClusteringState& s) { s.winner = 7; }},
      {"winner without cells",
       [](ClusteringState& s) {
         s.cells.clear();
         s.edges.clear();
       }},
  };
  for (const auto& [name, corrupt] : cases) {
    ClusteringState state = valid();
    corrupt(state);
    try {
      SensorClustering clustering(ClusteringOptions(), state);
      ADD_FAILURE() << name << " was accepted";
    } catch (const OptionsError&) {
      ADD_FAILURE() << name << " was reported as an options error";
    } catch (const std::invalid_argument& error) {
      EXPECT_EQ(std::string(error.what()).rfind("ClusteringState: ", 0), 0u) << error.what();
    }
  }
}

TEST(SensorClusteringTest, ExportImportContinuesExactlyAsAnUninterruptedRun) {
  const std::vector<Eigen::VectorXd> stream = ExcursionStream(3000, 7);
  for (const Search search : {Search::kPartial, Search::kExact}) {
    SCOPED_TRACE(NameOf(search));
    const ClusteringOptions options = FastForgettingOptions(search);
    SensorClustering uninterrupted(options);
    for (int k = 0; k < 1500; ++k) {
      uninterrupted.Observe(stream[k]);
    }
    SensorClustering restored(options, uninterrupted.ExportState());
    ExpectSameState(restored.ExportState(), uninterrupted.ExportState());
    std::size_t inserted = 0;
    std::size_t deleted = 0;
    std::size_t events = 0;
    for (int k = 1500; k < 3000; ++k) {
      const std::size_t cells = restored.cell_count();
      const Observation a = uninterrupted.Observe(stream[k]);
      const Observation b = restored.Observe(stream[k]);
      // kPartial: the bounds are not in the state, the first sample measures every cell.
      if (search == Search::kPartial && k == 1500) {
        EXPECT_EQ(b.scanned, cells);
      }
      ExpectSameObservation(a, b, k, search == Search::kExact);
      inserted += a.inserted ? 1 : 0;
      deleted += a.deleted;
      events += a.event ? 1 : 0;
    }
    EXPECT_GT(inserted, 0u);
    EXPECT_GT(deleted, 0u);
    EXPECT_GT(events, 0u);
    ExpectSameState(restored.ExportState(), uninterrupted.ExportState());
  }
}

TEST(SensorClusteringTest, ExportedStateIsConsistentOverALongRun) {
  const std::vector<Eigen::VectorXd> stream = ExcursionStream(5000, 11);
  SensorClustering clustering(FastForgettingOptions(Search::kPartial));
  std::size_t deleted = 0;
  for (std::size_t k = 0; k < stream.size(); ++k) {
    deleted += clustering.Observe(stream[k]).deleted;
    if (k % 250 != 0) {
      continue;
    }
    const ClusteringState state = clustering.ExportState();
    ASSERT_EQ(state.cells.size(), clustering.cell_count());
    ASSERT_EQ(state.edges.size(), clustering.edge_count());
    EXPECT_TRUE(CellsNotReachingWinner(state).empty()) << "sample " << k;
    for (const CellState& cell : state.cells) {
      EXPECT_LT(cell.id, state.next_id);
      EXPECT_EQ(clustering.representative(cell.id), cell.representative);
    }
    for (const EdgeState& edge : state.edges) {
      EXPECT_GE(edge.weight, clustering.options().t_edge);
      EXPECT_LE(edge.weight, 1.0);
    }
  }
  EXPECT_GT(deleted, 0u);
}

TEST(SensorClusteringTest, ExactSearchScansEveryCellAndPartialStopsEarly) {
  const std::vector<Eigen::VectorXd> stream = ExcursionStream(2000, 3);
  SensorClustering exact(FastForgettingOptions(Search::kExact));
  SensorClustering partial(FastForgettingOptions(Search::kPartial));
  std::size_t exact_scanned = 0;
  std::size_t partial_scanned = 0;
  for (const Eigen::VectorXd& sample : stream) {
    const std::size_t cells = exact.cell_count();
    const Observation observation = exact.Observe(sample);
    EXPECT_EQ(observation.scanned, cells);
    exact_scanned += observation.scanned;
    partial_scanned += partial.Observe(sample).scanned;
  }
  EXPECT_LT(partial_scanned, exact_scanned);
}

// A point moving slowly (about 0.1 p per sample) along a smooth closed curve
// in 24 dimensions, with noise of about 0.25 p.
std::vector<Eigen::VectorXd> CurveStream(int laps, int samples_per_lap, unsigned seed) {
  const int dimension = 24;
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<Eigen::VectorXd> stream;
  for (int k = 0; k < laps * samples_per_lap; ++k) {
    const double t = 2.0 * std::numbers::pi * k / samples_per_lap;
    Eigen::VectorXd x(dimension);
    for (int d = 0; d < dimension; ++d) {
      x[d] = 4.0 * std::sin((1 + d % 3) * t + 0.7 * d) + noise(random);
    }
    stream.push_back(x);
  }
  return stream;
}

// An orthonormal basis of a random plane in `dimension` dimensions.
Eigen::MatrixXd PlaneBasis(int dimension, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Eigen::MatrixXd basis(dimension, 2);
  for (Eigen::Index i = 0; i < basis.size(); ++i)
    basis.data()[i] = gauss(random);
  basis.col(0).normalize();
  basis.col(1) -= basis.col(0).dot(basis.col(1)) * basis.col(0);
  basis.col(1).normalize();
  return basis;
}

// A point wandering over a square of side `side` in the plane of `basis`
// (reflected at its edges), `step` per sample in a direction that turns
// slowly, with noise of norm about `noise` in every dimension; with
// probability `jump` a sample jumps to a random place of the square first.
std::vector<Eigen::VectorXd> WanderingStream(int samples, const Eigen::MatrixXd& basis, double side,
                                             double step, double noise, double jump,
                                             unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double noise_per_dimension = noise / std::sqrt(static_cast<double>(basis.rows()));
  Eigen::Vector2d at(side / 2.0, side / 2.0);
  double heading = 0.0;
  std::vector<Eigen::VectorXd> stream;
  for (int k = 0; k < samples; ++k) {
    if (uniform(random) < jump) {
      at = Eigen::Vector2d(side * uniform(random), side * uniform(random));
    }
    heading += 0.3 * gauss(random);
    at += step * Eigen::Vector2d(std::cos(heading), std::sin(heading));
    for (int d = 0; d < 2; ++d) {
      if (at[d] < 0.0 || at[d] > side) {
        at[d] = std::clamp(at[d], 0.0, side);
        heading += std::numbers::pi / 2.0;
      }
    }
    Eigen::VectorXd x = basis * at;
    for (Eigen::Index d = 0; d < x.size(); ++d)
      x[d] += noise_per_dimension * gauss(random);
    stream.push_back(std::move(x));
  }
  return stream;
}

// A grid of rows x columns cells `spacing` apart in the plane of `basis`,
// each with edges to its four neighbours, so that every cell reaches the winner.
ClusteringState GridNetwork(int rows, int columns, double spacing, const Eigen::MatrixXd& basis) {
  ClusteringState network;
  const auto id = [&](int row, int column) { return static_cast<CellId>(row * columns + column); };
  for (int row = 0; row < rows; ++row) {
    for (int column = 0; column < columns; ++column) {
      network.cells.push_back(CellState{
          id(row, column), basis * Eigen::Vector2d(row * spacing, column * spacing), 0.1});
      const std::pair<int, int> neighbours[] = {
          {row + 1, column}, {row - 1, column}, {row, column + 1}, {row, column - 1}};
      for (const auto& [r, c] : neighbours) {
        if (r >= 0 && r < rows && c >= 0 && c < columns)
          network.edges.push_back(EdgeState{id(row, column), id(r, c), 1.0});
      }
    }
  }
  network.winner = 0;
  network.next_id = static_cast<CellId>(rows * columns);
  return network;
}

struct ExactnessCounts {
  std::size_t samples = 0;
  std::size_t scanned = 0;
  std::size_t cells = 0;
  std::size_t fewer_neighbours = 0;  // samples with fewer than m cells within p * epsilon
  double moved = 0.0;                // sum of |x_t - x_(t-1)|
};

// Observes `stream` and checks each sample against an exact search over the
// state before it: the winner is the closest cell, a cell is inserted exactly
// when none lies within p, and when the m closest lie within p * epsilon,
// exactly those move (kPartial ranks them; the others stay).
ExactnessCounts ExpectExactRanking(SensorClustering& clustering,
                                   const std::vector<Eigen::VectorXd>& stream) {
  const ClusteringOptions& options = clustering.options();
  const double precision = options.precision;
  const auto m = static_cast<std::size_t>(options.neighbours);
  ExactnessCounts counts;
  for (std::size_t k = 0; k < stream.size() && !::testing::Test::HasFailure(); ++k) {
    const Eigen::VectorXd& sample = stream[k];
    if (k > 0)
      counts.moved += (sample - stream[k - 1]).norm();
    const ClusteringState before = clustering.ExportState();
    std::vector<std::pair<double, CellId>> by_distance;
    for (const CellState& cell : before.cells)
      by_distance.emplace_back((cell.representative - sample).norm(), cell.id);
    std::sort(by_distance.begin(), by_distance.end());
    const std::optional<CellId> nearest = clustering.NearestExact(sample);
    const Observation observation = clustering.Observe(sample);
    counts.samples += 1;
    counts.scanned += observation.scanned;
    counts.cells += before.cells.size();
    if (by_distance.empty()) {
      EXPECT_TRUE(observation.inserted) << "sample " << k;
      continue;
    }
    const bool far = by_distance.front().first > precision;
    EXPECT_EQ(observation.inserted, far) << "sample " << k;
    if (far)
      continue;
    EXPECT_EQ(observation.winner, *nearest) << "sample " << k;
    const bool stops =
        by_distance.size() >= m && by_distance[m - 1].first <= precision * options.epsilon;
    if (!stops) {
      ++counts.fewer_neighbours;
      EXPECT_EQ(observation.scanned, before.cells.size()) << "sample " << k;
      continue;
    }
    std::set<CellId> ranked;
    for (std::size_t i = 0; i < m; ++i)
      ranked.insert(by_distance[i].second);
    for (const CellState& cell : before.cells) {
      if (!clustering.HasCell(cell.id))
        continue;
      const bool moved = clustering.representative(cell.id) != cell.representative;
      EXPECT_EQ(moved, ranked.contains(cell.id)) << "sample " << k << " cell " << cell.id;
    }
  }
  return counts;
}

TEST(SensorClusteringTest, PartialSearchNeverMissesTheNearestCellsOnRandomStreams) {
  struct Case {
    const char* name;
    int dimension;
    double step;
    double jump;
  };
  for (const Case& c : {Case{"2 dimensions", 2, 0.15, 0.0}, Case{"24 dimensions", 24, 0.3, 0.0},
                        Case{"180 dimensions, jumps", 180, 0.15, 0.01}}) {
    SCOPED_TRACE(c.name);
    const std::vector<Eigen::VectorXd> stream =
        WanderingStream(6000, PlaneBasis(c.dimension, 17), 12.0, c.step, 0.1, c.jump, 17);
    SensorClustering clustering{ClusteringOptions()};
    const ExactnessCounts counts = ExpectExactRanking(clustering, stream);
    EXPECT_GT(clustering.cell_count(), 50u);
    EXPECT_GT(counts.fewer_neighbours, 0u);
    EXPECT_LT(counts.fewer_neighbours, counts.samples / 2);
    EXPECT_LT(counts.scanned, counts.cells / 2) << "the bound rules out most cells";
  }
}

TEST(SensorClusteringTest, PartialSearchNeverMissesTheNearestCellsAsCellsAreDeleted) {
  const std::vector<Eigen::VectorXd> stream = ExcursionStream(4000, 23);
  SensorClustering clustering(FastForgettingOptions(Search::kPartial));
  ExpectExactRanking(clustering, stream);
  EXPECT_GT(clustering.removed_count(), 20u);
}

// The bench's case on a small grid: cells 0.8 p apart, a slow noisy sample.
// With more noise, the samples move more than 2 * 1024 p in all, so that the
// bounds are rebased.
TEST(SensorClusteringTest, PartialSearchNeverMissesTheNearestCellOnADenseGrid) {
  const Eigen::MatrixXd basis = PlaneBasis(24, 29);
  for (const double noise : {0.05, 0.25}) {
    SCOPED_TRACE(noise);
    SensorClustering clustering(ClusteringOptions(), GridNetwork(20, 20, 0.8, basis));
    const std::vector<Eigen::VectorXd> stream =
        WanderingStream(noise < 0.1 ? 3000 : 6000, basis, 15.2, 0.1, noise, 0.0, 29);
    const ExactnessCounts counts = ExpectExactRanking(clustering, stream);
    if (noise > 0.1) {
      EXPECT_GT(counts.moved, 2.0 * 1024.0);
    }
    EXPECT_EQ(counts.fewer_neighbours, 0u);
    EXPECT_LT(counts.scanned, counts.cells / 5);
    std::printf("dense grid, noise %.2f p: %.1f of %.1f cells scanned per sample\n", noise,
                static_cast<double>(counts.scanned) / static_cast<double>(counts.samples),
                static_cast<double>(counts.cells) / static_cast<double>(counts.samples));
  }
}

TEST(SensorClusteringTest, PartialOrderingPicksTheExactWinnerOnASlowlyVaryingStream) {
  const std::vector<Eigen::VectorXd> stream = CurveStream(3, 2000, 5);
  SensorClustering clustering{ClusteringOptions()};
  const double precision = clustering.options().precision;
  std::size_t agree = 0;
  std::size_t events = 0;
  std::size_t scanned = 0;
  std::size_t cells = 0;
  for (const Eigen::VectorXd& sample : stream) {
    const std::optional<CellId> nearest = clustering.NearestExact(sample);
    const bool exact_inserts =
        !nearest || (clustering.representative(*nearest) - sample).norm() > precision;
    cells += clustering.cell_count();
    const Observation observation = clustering.Observe(sample);
    events += observation.event ? 1 : 0;
    scanned += observation.scanned;
    if (observation.inserted ? exact_inserts : (!exact_inserts && observation.winner == *nearest)) {
      ++agree;
    }
  }
  const auto n = static_cast<double>(stream.size());
  const double percent = 100.0 * static_cast<double>(agree) / n;
  std::printf(
      "partial vs exact winner: %.2f %% of %zu samples agree (%zu events, %zu cells at the end, "
      "%.1f of %.1f cells scanned per sample)\n",
      percent, stream.size(), events, clustering.cell_count(), static_cast<double>(scanned) / n,
      static_cast<double>(cells) / n);
  EXPECT_GE(percent, 99.0);
}

}  // namespace
}  // namespace ratem::clustering

namespace ratem::clustering {
namespace {

TEST(SensorClusteringHysteresisTest, WinnerChangesOnlyToAClearlyCloserCell) {
  // Two cells 2 apart on a line; samples walk from the first to the second.
  for (const double hysteresis : {1.0, 0.7}) {
    ClusteringOptions o;
    o.precision = 1.5;
    o.lambda = 0.05;
    o.alpha0 = 0.01;  // cells barely move
    o.hysteresis = hysteresis;
    SensorClustering c(o);
    const auto at = [](double x) { return Eigen::VectorXd::Constant(1, x); };
    const CellId a = c.Observe(at(0.0)).winner;
    const CellId b = c.Observe(at(2.0)).winner;
    c.Observe(at(0.0));
    ASSERT_EQ(c.winner(), a);
    // 1.1 is closer to b (0.9) than to a (1.1), but not by the factor 0.7.
    const Observation near_middle = c.Observe(at(1.1));
    // 1.4: 0.6 from b against 1.4 from a: clearly closer.
    const Observation past = c.Observe(at(1.4));
    if (hysteresis == 1.0) {
      EXPECT_EQ(near_middle.winner, b);
      EXPECT_TRUE(near_middle.event.has_value());
    } else {
      EXPECT_EQ(near_middle.winner, a);
      EXPECT_FALSE(near_middle.event.has_value());
      EXPECT_EQ(past.winner, b);
      EXPECT_EQ(past.event, b);
    }
  }
  ClusteringOptions bad;
  bad.hysteresis = 0.0;
  EXPECT_THROW(Validate(bad), ratem::OptionsError);
  bad.hysteresis = 1.2;
  EXPECT_THROW(Validate(bad), ratem::OptionsError);
}

}  // namespace
}  // namespace ratem::clustering
