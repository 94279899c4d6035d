#include "pchekov/roadmap.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <thread>

#include "../src/ompl_roadmap.h"
#include "pchekov/error.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::TempFile;

// the probe (a 3 cm sphere) sits at (0.45, 0, 0.1) when q = 0 and sweeps a circle of radius
// 0.45 m about z when only s0 turns
constexpr const char* kProbe = R"(type="sphere" size="0.03" pos="0.05 0 0")";

// a box over the q = 0 probe position (so the straight s0 = -0.9 -> +0.9 motion collides) and a
// sphere above the base
constexpr const char* kObstacles = R"(
    <geom name="block" type="box" pos="0.45 0 0.1" size="0.06 0.06 0.06"/>
    <geom name="ball" type="sphere" pos="0 0.3 0.3" size="0.08"/>)";

// the same block moved by 1 cm: another scene
constexpr const char* kMovedObstacles = R"(
    <geom name="block" type="box" pos="0.46 0 0.1" size="0.06 0.06 0.06"/>
    <geom name="ball" type="sphere" pos="0 0.3 0.3" size="0.08"/>)";

// a closed cage of 2 cm walls around the q = 0 probe position (inner half-size 6 cm)
constexpr const char* kCage = R"(
    <geom type="box" pos="0.52 0 0.1" size="0.01 0.08 0.08"/>
    <geom type="box" pos="0.38 0 0.1" size="0.01 0.08 0.08"/>
    <geom type="box" pos="0.45 0.07 0.1" size="0.08 0.01 0.08"/>
    <geom type="box" pos="0.45 -0.07 0.1" size="0.08 0.01 0.08"/>
    <geom type="box" pos="0.45 0 0.17" size="0.08 0.08 0.01"/>
    <geom type="box" pos="0.45 0 0.03" size="0.08 0.08 0.01"/>)";

RoadmapSettings TestSettings() {
  RoadmapSettings settings;
  settings.nodes = 150;
  settings.neighbors = 10;
  settings.edge_resolution = 0.01;
  settings.seed = 7;
  return settings;
}

Eigen::VectorXd Arm(double s0) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q[0] = s0;
  return q;
}

// a scene, its robot and checker, alive for the whole test program
struct Scene {
  explicit Scene(const std::string& obstacles)
      : file(ProbeArmXml(kProbe, obstacles)), robot(Robot::Load(file.path())), checker(robot) {}
  TempFile file;
  Robot robot;
  CollisionChecker checker;
};

const Scene& BlockScene() {
  static const Scene scene(kObstacles);
  return scene;
}

// destroyed before the scene it depends on (made after it)
const Roadmap& BlockRoadmap() {
  static const Roadmap roadmap = Roadmap::Build(BlockScene().checker, TestSettings());
  return roadmap;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void Spit(const std::string& path, const std::string& content) {
  std::ofstream(path, std::ios::binary) << content;
}

// a fresh folder under /tmp, removed at destruction
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ =
        "/tmp/pchekov_roadmap_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
    std::filesystem::remove_all(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

void ExpectSameRoadmap(const Roadmap& a, const Roadmap& b) {
  ASSERT_EQ(a.size(), b.size());
  for (int i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.milestones()[i], b.milestones()[i]) << "milestone " << i;  // bit for bit
  }
  EXPECT_EQ(a.edges(), b.edges());
}

// runs `f`, which must throw pchekov::Error whose message names `path` and contains `what`
template <typename F>
void ExpectErrorNaming(F f, const std::string& path, const std::string& what) {
  try {
    f();
    ADD_FAILURE() << "no pchekov::Error thrown (expected one naming " << path << ")";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(what), std::string::npos) << message;
  }
}

// --- build ---------------------------------------------------------------------------------

TEST(RoadmapTest, BuildGivesFreeMilestonesAndValidEdges) {
  const CollisionChecker& checker = BlockScene().checker;
  const Roadmap& roadmap = BlockRoadmap();
  const RoadmapSettings settings = TestSettings();
  ASSERT_EQ(roadmap.size(), settings.nodes);
  ASSERT_EQ(static_cast<int>(roadmap.milestones().size()), settings.nodes);
  for (const Eigen::VectorXd& q : roadmap.milestones()) {
    ASSERT_EQ(q.size(), 7);
    EXPECT_NO_THROW(BlockScene().robot.CheckConfiguration(q, "milestone"));
    EXPECT_FALSE(checker.InCollision(q));
  }
  EXPECT_EQ(roadmap.edge_count(), static_cast<int>(roadmap.edges().size()));
  // milestone i tries its min(i, neighbors) nearest predecessors; the obstacles reject some
  int attempts = 0;
  for (int i = 0; i < settings.nodes; ++i) attempts += std::min(i, settings.neighbors);
  EXPECT_GT(roadmap.edge_count(), settings.nodes);
  EXPECT_LT(roadmap.edge_count(), attempts);
  for (size_t i = 0; i < roadmap.edges().size(); ++i) {
    const auto [a, b] = roadmap.edges()[i];
    ASSERT_LT(a, b);
    ASSERT_GE(a, 0);
    ASSERT_LT(b, roadmap.size());
    if (i > 0) {
      EXPECT_LT(roadmap.edges()[i - 1], roadmap.edges()[i]);
    }
    EXPECT_TRUE(
        checker
            .CheckEdge(roadmap.milestones()[a], roadmap.milestones()[b], settings.edge_resolution)
            .valid)
        << "edge " << a << " - " << b;
  }
}

TEST(RoadmapTest, BuildRejectsBadSettings) {
  const CollisionChecker& checker = BlockScene().checker;
  RoadmapSettings settings = TestSettings();
  settings.nodes = 0;
  ExpectErrorNaming([&] { Roadmap::Build(checker, settings); }, "Roadmap::Build", "nodes");
  settings = TestSettings();
  settings.neighbors = 0;
  ExpectErrorNaming([&] { Roadmap::Build(checker, settings); }, "Roadmap::Build", "neighbors");
  settings = TestSettings();
  settings.edge_resolution = 0;
  ExpectErrorNaming([&] { Roadmap::Build(checker, settings); }, "Roadmap::Build",
                    "edge_resolution");
}

TEST(RoadmapTest, BuildThrowsWhenNothingIsFree) {
  // a block that holds the whole workspace
  const Scene full(R"(<geom type="box" pos="0 0 0" size="1 1 1"/>)");
  RoadmapSettings settings = TestSettings();
  settings.nodes = 5;
  ExpectErrorNaming([&] { Roadmap::Build(full.checker, settings); }, "Roadmap::Build",
                    "found only 0 of 5 collision-free configurations");
}

TEST(RoadmapTest, BuildIsDeterministic) {
  const CollisionChecker& checker = BlockScene().checker;
  const Roadmap& first = BlockRoadmap();
  // the same seed while another build (another seed) runs on a second thread
  RoadmapSettings other = TestSettings();
  other.seed = 8;
  std::unique_ptr<Roadmap> different;
  std::thread concurrent(
      [&] { different = std::make_unique<Roadmap>(Roadmap::Build(checker, other)); });
  const Roadmap again = Roadmap::Build(checker, TestSettings());
  concurrent.join();
  ExpectSameRoadmap(first, again);

  ASSERT_EQ(different->size(), first.size());
  int same = 0;
  for (int i = 0; i < first.size(); ++i)
    same += first.milestones()[i] == different->milestones()[i];
  EXPECT_EQ(same, 0);
  EXPECT_NE(first.edges(), different->edges());
}

// Roadmap::Build's OMPL planner against the alternatives behind `pchekov roadmap --compare`:
// PRM and LazyPRM (edges checked afterwards, on several threads) give the same graph
TEST(RoadmapTest, PrmAndLazyPrmGiveTheSameGraph) {
  const CollisionChecker& checker = BlockScene().checker;
  RoadmapSettings settings = TestSettings();
  settings.nodes = 60;
  using internal::RoadmapPlanner;
  const internal::RoadmapGraph prm = internal::GrowRoadmap(checker, settings, RoadmapPlanner::kPrm);
  const internal::RoadmapGraph lazy =
      internal::GrowRoadmap(checker, settings, RoadmapPlanner::kLazyPrm, 3);
  const Roadmap a = Roadmap::FromGraph(checker, settings, prm.milestones, prm.edges);
  const Roadmap b = Roadmap::FromGraph(checker, settings, lazy.milestones, lazy.edges);
  ExpectSameRoadmap(a, b);
  EXPECT_GT(a.edge_count(), 0);
}

TEST(RoadmapTest, FromGraphKeepsTheGivenGraphAndRefusesBadIndices) {
  const CollisionChecker& checker = BlockScene().checker;
  const Roadmap& built = BlockRoadmap();
  const Roadmap copy =
      Roadmap::FromGraph(checker, TestSettings(), built.milestones(), built.edges());
  ExpectSameRoadmap(built, copy);
  const std::vector<Eigen::VectorXd> two = {built.milestones()[0], built.milestones()[1]};
  EXPECT_THROW(Roadmap::FromGraph(checker, TestSettings(), two, {{0, 2}}), Error);
  EXPECT_THROW(Roadmap::FromGraph(checker, TestSettings(), two, {{1, 1}}), Error);
  EXPECT_THROW(Roadmap::FromGraph(checker, TestSettings(), {Eigen::VectorXd::Zero(3)}, {}), Error);
}

// --- files ---------------------------------------------------------------------------------

TEST(RoadmapTest, SaveLoadRoundTrip) {
  const CollisionChecker& checker = BlockScene().checker;
  const Roadmap& roadmap = BlockRoadmap();
  TempFile file("", ".json");
  roadmap.Save(file.path());
  const Roadmap loaded = Roadmap::Load(file.path(), checker, TestSettings());
  ExpectSameRoadmap(roadmap, loaded);
  const auto a = roadmap.Query(Arm(-0.9), Arm(0.9), 2);
  const auto b = loaded.Query(Arm(-0.9), Arm(0.9), 2);
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
}

TEST(RoadmapTest, LoadRejectsBadFiles) {
  const CollisionChecker& checker = BlockScene().checker;
  const RoadmapSettings settings = TestSettings();
  TempFile good("", ".json");
  BlockRoadmap().Save(good.path());
  const std::string content = Slurp(good.path());
  TempFile bad("", ".json");
  auto load = [&](const RoadmapSettings& s = TestSettings()) {
    return [&bad, &checker, s] { Roadmap::Load(bad.path(), checker, s); };
  };

  ExpectErrorNaming([&] { Roadmap::Load("/tmp/pchekov_no_such_roadmap.json", checker, settings); },
                    "/tmp/pchekov_no_such_roadmap.json", "cannot open");
  Spit(bad.path(), content.substr(0, content.size() / 2));
  ExpectErrorNaming(load(), bad.path(), "corrupt");
  Spit(bad.path(), content.substr(0, content.size() - 3));
  ExpectErrorNaming(load(), bad.path(), "corrupt");
  Spit(bad.path(), "\x01\x02garbage{]");
  ExpectErrorNaming(load(), bad.path(), "corrupt");
  Spit(bad.path(), "");
  ExpectErrorNaming(load(), bad.path(), "corrupt");
  Spit(bad.path(), "[1, 2, 3]");
  ExpectErrorNaming(load(), bad.path(), "not a pchekov roadmap");

  auto edited = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json j = nlohmann::json::parse(content);
    edit(j);
    Spit(bad.path(), j.dump());
  };
  edited([](nlohmann::json& j) { j["version"] = 2; });
  ExpectErrorNaming(load(), bad.path(), "version 2");
  edited([](nlohmann::json& j) { j["arm"] = "left"; });
  ExpectErrorNaming(load(), bad.path(), "arm 'left'");
  edited([](nlohmann::json& j) { j["milestones"][3] = {0.1, 0.2}; });
  ExpectErrorNaming(load(), bad.path(), "milestone 3");
  edited([](nlohmann::json& j) { j["milestones"].erase(j["milestones"].size() - 1); });
  ExpectErrorNaming(load(), bad.path(), "149 milestones");
  edited([](nlohmann::json& j) { j["edges"][0] = {0, 150}; });
  ExpectErrorNaming(load(), bad.path(), "edge (0, 150)");
  edited([](nlohmann::json& j) { j.erase("edges"); });
  ExpectErrorNaming(load(), bad.path(), "corrupt");

  // the good file, but another scene or other settings
  const Scene moved(kMovedObstacles);
  ExpectErrorNaming([&] { Roadmap::Load(good.path(), moved.checker, settings); }, good.path(),
                    "another scene");
  RoadmapSettings other = settings;
  other.nodes = 151;
  ExpectErrorNaming([&] { Roadmap::Load(good.path(), checker, other); }, good.path(), "nodes");
  other = settings;
  other.neighbors = 11;
  ExpectErrorNaming([&] { Roadmap::Load(good.path(), checker, other); }, good.path(), "neighbors");
  other = settings;
  other.edge_resolution = 0.02;
  ExpectErrorNaming([&] { Roadmap::Load(good.path(), checker, other); }, good.path(),
                    "edge_resolution");
  other = settings;
  other.seed = 8;
  ExpectErrorNaming([&] { Roadmap::Load(good.path(), checker, other); }, good.path(), "seed");
  EXPECT_NO_THROW(Roadmap::Load(good.path(), checker, settings));
}

TEST(RoadmapTest, LoadOrBuildCachesAndRebuilds) {
  const CollisionChecker& checker = BlockScene().checker;
  const RoadmapSettings settings = TestSettings();
  TempDir dir;
  const std::string cache_dir = dir.path() + "/nested/cache";  // made on demand
  const std::string path = Roadmap::CachePath(checker, settings, cache_dir);
  EXPECT_EQ(path.rfind(cache_dir + "/roadmap-right-", 0), 0u) << path;
  EXPECT_EQ(path.substr(path.size() - 5), ".json");
  ASSERT_FALSE(std::filesystem::exists(path));

  const Roadmap built = Roadmap::LoadOrBuild(checker, settings, cache_dir);
  ASSERT_TRUE(std::filesystem::exists(path));
  ExpectSameRoadmap(built, BlockRoadmap());
  // the second call reads the file: a rebuild would replace it (atomic rename, new inode)
  struct stat before, after;
  ASSERT_EQ(::stat(path.c_str(), &before), 0);
  const Roadmap loaded = Roadmap::LoadOrBuild(checker, settings, cache_dir);
  ASSERT_EQ(::stat(path.c_str(), &after), 0);
  EXPECT_EQ(before.st_ino, after.st_ino);
  ExpectSameRoadmap(built, loaded);

  // the same scene from another file (a separately compiled model) shares the cache file;
  // another scene and other settings have other cache files
  const Scene same(kObstacles);
  EXPECT_EQ(Roadmap::CachePath(same.checker, settings, cache_dir), path);
  const Scene moved(kMovedObstacles);
  EXPECT_NE(Roadmap::CachePath(moved.checker, settings, cache_dir), path);
  RoadmapSettings other = settings;
  other.seed = 8;
  EXPECT_NE(Roadmap::CachePath(checker, other, cache_dir), path);

  // a corrupt cache file is rebuilt and rewritten, not thrown
  const std::string content = Slurp(path);
  Spit(path, content.substr(0, content.size() / 3));
  const Roadmap rebuilt = Roadmap::LoadOrBuild(checker, settings, cache_dir);
  ExpectSameRoadmap(built, rebuilt);
  EXPECT_EQ(Slurp(path), content);

  EXPECT_THROW(Roadmap::CachePath(checker, settings, ""), Error);
}

// --- queries -------------------------------------------------------------------------------

// shortest start -> goal length (rad) over the roadmap plus the start's and goal's k nearest
// milestones, all connections checked up front; infinity when there is no path
double ReferenceShortest(const Roadmap& roadmap, const CollisionChecker& checker,
                         const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                         const RoadmapSettings& settings) {
  const int n = roadmap.size();
  std::vector<Eigen::VectorXd> q = roadmap.milestones();
  q.push_back(start);
  q.push_back(goal);
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> w(n + 2, std::vector<double>(n + 2, inf));
  auto join = [&](int a, int b) { w[a][b] = w[b][a] = (q[a] - q[b]).norm(); };
  for (const auto& [a, b] : roadmap.edges()) join(a, b);
  for (int end : {n, n + 1}) {
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return (q[a] - q[end]).norm() < (q[b] - q[end]).norm(); });
    for (int j = 0; j < settings.neighbors; ++j) {
      const int m = order[j];
      const bool valid = end == n ? checker.CheckEdge(start, q[m], settings.edge_resolution).valid
                                  : checker.CheckEdge(q[m], goal, settings.edge_resolution).valid;
      if (valid) join(end, m);
    }
  }
  if (checker.CheckEdge(start, goal, settings.edge_resolution).valid) join(n, n + 1);
  // dense dijkstra
  std::vector<double> dist(n + 2, inf);
  std::vector<bool> done(n + 2, false);
  dist[n] = 0;
  for (int iteration = 0; iteration < n + 2; ++iteration) {
    int u = -1;
    for (int v = 0; v < n + 2; ++v) {
      if (!done[v] && (u < 0 || dist[v] < dist[u])) u = v;
    }
    if (dist[u] == inf) break;
    done[u] = true;
    for (int v = 0; v < n + 2; ++v) dist[v] = std::min(dist[v], dist[u] + w[u][v]);
  }
  return dist[n + 1];
}

TEST(RoadmapTest, QueryPathsJoinStartAndGoalByValidEdges) {
  const CollisionChecker& checker = BlockScene().checker;
  const Roadmap& roadmap = BlockRoadmap();
  const double resolution = TestSettings().edge_resolution;
  Eigen::VectorXd start = Arm(-0.9), goal = Arm(0.9);
  start[3] = 0.2;  // off the milestones' grid of values, so nothing coincides by chance
  goal[5] = -0.3;
  ASSERT_FALSE(checker.CheckEdge(start, goal, resolution).valid);  // the block is in the way

  const std::vector<Path> paths = roadmap.Query(start, goal, 4);
  ASSERT_GE(paths.size(), 2u);
  ASSERT_LE(paths.size(), 4u);
  for (size_t k = 0; k < paths.size(); ++k) {
    const Path& path = paths[k];
    ASSERT_GE(path.size(), 3u);  // through the roadmap
    EXPECT_EQ(path.front(), start);
    EXPECT_EQ(path.back(), goal);
    for (size_t i = 0; i + 1 < path.size(); ++i) {
      EXPECT_TRUE(checker.CheckEdge(path[i], path[i + 1], resolution).valid)
          << "path " << k << " segment " << i;
    }
    if (k > 0) {
      EXPECT_GE(PathLength(path), PathLength(paths[k - 1]) - 1e-12) << "path " << k;
      for (size_t j = 0; j < k; ++j) EXPECT_NE(path, paths[j]) << k << " vs " << j;
    }
  }
  // the first of several is the single shortest, by an independent search
  const std::vector<Path> one = roadmap.Query(start, goal, 1);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0], paths[0]);
  EXPECT_NEAR(PathLength(paths[0]),
              ReferenceShortest(roadmap, checker, start, goal, TestSettings()), 1e-9);
}

TEST(RoadmapTest, QueryTakesTheStraightSegmentFirstWhenFree) {
  const Roadmap& roadmap = BlockRoadmap();
  const Eigen::VectorXd start = Arm(-1.2), goal = Arm(-0.6);
  const std::vector<Path> paths = roadmap.Query(start, goal, 2);
  ASSERT_EQ(paths.size(), 2u);
  ASSERT_EQ(paths[0].size(), 2u);
  EXPECT_EQ(paths[0][0], start);
  EXPECT_EQ(paths[0][1], goal);
  EXPECT_GT(paths[1].size(), 2u);
  EXPECT_GE(PathLength(paths[1]), PathLength(paths[0]));
}

TEST(RoadmapTest, QueryIsThreadSafe) {
  const Roadmap& roadmap = BlockRoadmap();
  const std::vector<Path> expected = roadmap.Query(Arm(-0.9), Arm(0.9), 2);
  ASSERT_FALSE(expected.empty());
  std::vector<std::vector<Path>> results(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] { results[t] = roadmap.Query(Arm(-0.9), Arm(0.9), 2); });
  }
  for (auto& th : threads) th.join();
  for (const auto& r : results) EXPECT_EQ(r, expected);
}

TEST(RoadmapTest, QueryIntoAClosedCageIsEmpty) {
  const Scene cage(kCage);
  const Roadmap roadmap = Roadmap::Build(cage.checker, TestSettings());
  const Eigen::VectorXd inside = Arm(0.0), outside = Arm(2.0);
  ASSERT_FALSE(cage.checker.InCollision(inside));
  ASSERT_FALSE(cage.checker.InCollision(outside));
  EXPECT_TRUE(roadmap.Query(outside, inside, 2).empty());
  EXPECT_TRUE(roadmap.Query(inside, outside, 2).empty());
  // outside to outside still works
  EXPECT_FALSE(roadmap.Query(outside, Arm(-2.0), 2).empty());
}

TEST(RoadmapTest, QueryRejectsBadInput) {
  const Roadmap& roadmap = BlockRoadmap();
  ExpectErrorNaming([&] { roadmap.Query(Arm(0.0), Arm(0.9)); }, "Roadmap::Query", "start");
  ExpectErrorNaming([&] { roadmap.Query(Arm(0.9), Arm(0.0)); }, "Roadmap::Query", "goal");
  ExpectErrorNaming([&] { roadmap.Query(Eigen::VectorXd::Zero(6), Arm(0.9)); }, "Roadmap::Query",
                    "start");
  ExpectErrorNaming([&] { roadmap.Query(Arm(-0.9), Arm(0.9), 0); }, "Roadmap::Query", "max_paths");
}

}  // namespace
}  // namespace pchekov
