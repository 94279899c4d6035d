#include "pchekov/roadmap.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <queue>
#include <set>
#include <sstream>

#include "hash.h"
#include "ompl_roadmap.h"
#include "pchekov/error.h"
#include "pchekov/io.h"

namespace pchekov {
namespace {

constexpr int kFormatVersion = 1;
constexpr const char* kFormatName = "pchekov-roadmap";
constexpr internal::RoadmapPlanner kPlanner = internal::RoadmapPlanner::kPrm;

using Clock = std::chrono::steady_clock;

// 64-bit FNV-1a
uint64_t SettingsHash(const RoadmapSettings& s) {
  // {:a} prints the resolution exactly, as printf's %a (the text, so the cache names, as before)
  return internal::Fnv1a(fmt::format("{} v{} {} nodes={} neighbors={} edge_resolution={:a} seed={}",
                                     kFormatName, kFormatVersion, internal::PlannerName(kPlanner),
                                     s.nodes, s.neighbors, s.edge_resolution, s.seed));
}

void CheckSettings(const RoadmapSettings& s, const std::string& function) {
  if (s.nodes < 1) {
    throw Error(fmt::format("{}: settings.nodes must be >= 1, got {}", function, s.nodes));
  }
  if (s.neighbors < 1) {
    throw Error(fmt::format("{}: settings.neighbors must be >= 1, got {}", function, s.neighbors));
  }
  if (!(s.edge_resolution > 0) || !std::isfinite(s.edge_resolution)) {
    throw Error(fmt::format("{}: settings.edge_resolution must be finite and > 0 m, got {:g}",
                            function, s.edge_resolution));
  }
}

int CountComponents(int n, const std::vector<std::pair<int, int>>& edges) {
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  int components = n;
  for (const auto& [a, b] : edges) {
    const int ra = find(a), rb = find(b);
    if (ra != rb) {
      parent[ra] = rb;
      --components;
    }
  }
  return components;
}

std::string PairsText(const CollisionChecker& checker, const Eigen::VectorXd& q) {
  std::string text;
  for (const auto& [a, b] : checker.CollidingPairs(q)) {
    text += (text.empty() ? "" : ", ") + a + " -- " + b;
  }
  return text;
}

}  // namespace

// --- construction --------------------------------------------------------------------------

Roadmap::Roadmap(const CollisionChecker& checker, const RoadmapSettings& settings,
                 std::vector<Eigen::VectorXd> milestones, std::vector<std::pair<int, int>> edges)
    : checker_(&checker), settings_(settings), milestones_(std::move(milestones)) {
  // undirected, each edge once as (i < j), no self-loops
  for (auto& [a, b] : edges) {
    if (a > b) std::swap(a, b);
  }
  edges.erase(std::remove_if(edges.begin(), edges.end(),
                             [](const std::pair<int, int>& e) { return e.first == e.second; }),
              edges.end());
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  edges_ = std::move(edges);
  adjacency_.assign(milestones_.size(), {});
  for (const auto& [a, b] : edges_) {
    const double cost = (milestones_[a] - milestones_[b]).norm();
    adjacency_[a].push_back({b, cost});
    adjacency_[b].push_back({a, cost});
  }
  for (auto& list : adjacency_) {
    std::sort(list.begin(), list.end(),
              [](const Neighbor& x, const Neighbor& y) { return x.node < y.node; });
  }
}

Roadmap Roadmap::FromGraph(const CollisionChecker& checker, const RoadmapSettings& settings,
                           std::vector<Eigen::VectorXd> milestones,
                           std::vector<std::pair<int, int>> edges) {
  const int n = static_cast<int>(milestones.size());
  for (int i = 0; i < n; ++i) {
    if (milestones[i].size() != checker.robot().dof()) {
      throw Error(fmt::format("Roadmap::FromGraph: milestone {} has {} joints, not {}", i,
                              milestones[i].size(), checker.robot().dof()));
    }
  }
  for (const auto& [a, b] : edges) {
    if (a < 0 || b < 0 || a >= n || b >= n || a == b) {
      throw Error(fmt::format(
          "Roadmap::FromGraph: edge ({}, {}) is not a pair of distinct milestones of {}", a, b, n));
    }
  }
  return Roadmap(checker, settings, std::move(milestones), std::move(edges));
}

Roadmap Roadmap::Build(const CollisionChecker& checker, const RoadmapSettings& settings) {
  CheckSettings(settings, "Roadmap::Build");
  const auto start = Clock::now();
  const internal::RoadmapGraph graph = internal::GrowRoadmap(checker, settings, kPlanner);
  Roadmap roadmap(checker, settings, graph.milestones, graph.edges);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  spdlog::info(
      "roadmap: built {} milestones, {} edges, {} components in {:.2f} s ({}, seed {}, {} samples, "
      "{} edge checks)",
      roadmap.size(), roadmap.edge_count(), CountComponents(roadmap.size(), roadmap.edges_),
      seconds, internal::PlannerName(kPlanner), settings.seed, graph.samples, graph.edge_checks);
  return roadmap;
}

int Roadmap::size() const { return static_cast<int>(milestones_.size()); }
int Roadmap::edge_count() const { return static_cast<int>(edges_.size()); }
const std::vector<Eigen::VectorXd>& Roadmap::milestones() const { return milestones_; }
const std::vector<std::pair<int, int>>& Roadmap::edges() const { return edges_; }

// --- files ---------------------------------------------------------------------------------

void Roadmap::Save(const std::string& path) const {
  const Robot& robot = checker_->robot();
  nlohmann::json header;
  header["format"] = kFormatName;
  header["version"] = kFormatVersion;
  header["model_hash"] = robot.model_hash();
  header["arm"] = robot.arm();
  header["joints"] = robot.joint_names();
  header["settings"] = {{"nodes", settings_.nodes},
                        {"neighbors", settings_.neighbors},
                        {"edge_resolution", settings_.edge_resolution},
                        {"seed", settings_.seed}};
  header["planner"] = internal::PlannerName(kPlanner);
  // one header field, milestone or row of edges per line: readable with head, diffable
  std::string text = "{\n";
  for (auto it = header.begin(); it != header.end(); ++it) {
    text += "  " + nlohmann::json(it.key()).dump() + ": " + it.value().dump() + ",\n";
  }
  text += "  \"milestones\": [";
  for (size_t i = 0; i < milestones_.size(); ++i) {
    const Eigen::VectorXd& q = milestones_[i];
    text += (i ? ",\n    " : "\n    ") +
            nlohmann::json(std::vector<double>(q.data(), q.data() + q.size())).dump();
  }
  text += "\n  ],\n  \"edges\": [";
  constexpr size_t kEdgesPerLine = 12;
  for (size_t i = 0; i < edges_.size(); ++i) {
    text += i == 0 ? "\n    " : (i % kEdgesPerLine == 0 ? ",\n    " : ", ");
    text += fmt::format("[{}, {}]", edges_[i].first, edges_[i].second);
  }
  text += "\n  ]\n}\n";
  WriteFileAtomic(path, text);
}

Roadmap Roadmap::Load(const std::string& path, const CollisionChecker& checker,
                      const RoadmapSettings& settings) {
  CheckSettings(settings, "Roadmap::Load");
  const auto start = Clock::now();
  const std::string where = "Roadmap::Load: '" + path + "'";
  std::ifstream file(path, std::ios::binary);
  if (!file) throw Error(where + ": cannot open the file (" + std::strerror(errno) + ")");
  std::stringstream content;
  content << file.rdbuf();

  const Robot& robot = checker.robot();
  const int dof = robot.dof();
  std::vector<Eigen::VectorXd> milestones;
  std::vector<std::pair<int, int>> edges;
  try {
    const nlohmann::json in = nlohmann::json::parse(content.str());
    if (!in.is_object() || !in.contains("format") || in.at("format") != kFormatName) {
      throw Error(where + ": not a pchekov roadmap file");
    }
    const int version = in.at("version").get<int>();
    if (version != kFormatVersion) {
      throw Error(
          fmt::format("{}: format version {}, expected {}", where, version, kFormatVersion));
    }
    const std::string hash = in.at("model_hash").get<std::string>();
    const std::string expected_hash = robot.model_hash();
    if (hash != expected_hash) {
      throw Error(where + ": built for another scene (model hash " + hash + ", this scene " +
                  expected_hash + ")");
    }
    const std::string arm = in.at("arm").get<std::string>();
    if (arm != robot.arm()) {
      throw Error(where + ": built for arm '" + arm + "', expected '" + robot.arm() + "'");
    }
    if (in.at("joints").get<std::vector<std::string>>() != robot.joint_names()) {
      throw Error(where + ": built for other joints than " + robot.joint_names().front() + "...");
    }
    const nlohmann::json& s = in.at("settings");
    auto check_setting = [&](const char* name, auto requested) {
      const auto saved = s.at(name).get<decltype(requested)>();
      if (saved != requested) {
        // {} prints a double exactly (the shortest text that reads back to it)
        throw Error(fmt::format("{}: built with settings.{} = {}, requested {}", where, name, saved,
                                requested));
      }
    };
    check_setting("nodes", static_cast<int64_t>(settings.nodes));
    check_setting("neighbors", static_cast<int64_t>(settings.neighbors));
    check_setting("edge_resolution", settings.edge_resolution);
    check_setting("seed", static_cast<int64_t>(settings.seed));

    for (const nlohmann::json& q : in.at("milestones")) {
      const std::vector<double> values = q.get<std::vector<double>>();
      if (static_cast<int>(values.size()) != dof) {
        throw Error(fmt::format("{}: milestone {} has {} values, expected {}", where,
                                milestones.size(), values.size(), dof));
      }
      milestones.push_back(Eigen::Map<const Eigen::VectorXd>(values.data(), dof));
      try {
        robot.CheckConfiguration(milestones.back(), "milestone", 1e-9);
      } catch (const Error& e) {
        throw Error(fmt::format("{}: milestone {}: {}", where, milestones.size() - 1, e.what()));
      }
    }
    if (static_cast<int>(milestones.size()) != settings.nodes) {
      throw Error(fmt::format("{}: has {} milestones, settings.nodes is {} (truncated?)", where,
                              milestones.size(), settings.nodes));
    }
    const int n = static_cast<int>(milestones.size());
    for (const nlohmann::json& e : in.at("edges")) {
      const auto pair = e.get<std::pair<int, int>>();
      if (pair.first < 0 || pair.first >= n || pair.second < 0 || pair.second >= n ||
          pair.first == pair.second) {
        throw Error(fmt::format("{}: edge ({}, {}) is not between two of the {} milestones", where,
                                pair.first, pair.second, n));
      }
      edges.push_back(pair);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": corrupt or truncated roadmap file (" + e.what() + ")");
  }
  Roadmap roadmap(checker, settings, std::move(milestones), std::move(edges));
  spdlog::info("roadmap: loaded {} milestones, {} edges from {} in {:.3f} s", roadmap.size(),
               roadmap.edge_count(), path,
               std::chrono::duration<double>(Clock::now() - start).count());
  return roadmap;
}

std::string Roadmap::CachePath(const CollisionChecker& checker, const RoadmapSettings& settings,
                               const std::string& cache_dir) {
  CheckSettings(settings, "Roadmap::CachePath");
  if (cache_dir.empty()) throw Error("Roadmap::CachePath: cache_dir is empty");
  std::error_code error;
  std::filesystem::create_directories(cache_dir, error);
  if (error) {
    throw Error("Roadmap::CachePath: cannot create cache_dir '" + cache_dir +
                "': " + error.message());
  }
  const Robot& robot = checker.robot();
  return cache_dir + "/roadmap-" + robot.arm() + "-" + robot.model_hash() + "-" +
         internal::Hex16(SettingsHash(settings)) + ".json";
}

Roadmap Roadmap::LoadOrBuild(const CollisionChecker& checker, const RoadmapSettings& settings,
                             const std::string& cache_dir) {
  const std::string path = CachePath(checker, settings, cache_dir);
  if (std::filesystem::exists(path)) {
    try {
      return Load(path, checker, settings);
    } catch (const Error& e) {
      spdlog::warn("{}; rebuilding it", e.what());
    }
  }
  Roadmap roadmap = Build(checker, settings);
  try {
    roadmap.Save(path);
  } catch (const Error& e) {
    spdlog::warn("roadmap: cache not written: {}", e.what());
  }
  return roadmap;
}

// --- queries -------------------------------------------------------------------------------

std::vector<Path> Roadmap::Query(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                 int max_paths) const {
  const Robot& robot = checker_->robot();
  if (max_paths < 1) {
    throw Error(fmt::format("Roadmap::Query: max_paths must be >= 1, got {}", max_paths));
  }
  robot.CheckConfiguration(start, "Roadmap::Query: start");
  robot.CheckConfiguration(goal, "Roadmap::Query: goal");
  if (checker_->InCollision(start)) {
    throw Error("Roadmap::Query: start is in collision (" + PairsText(*checker_, start) + ")");
  }
  if (checker_->InCollision(goal)) {
    throw Error("Roadmap::Query: goal is in collision (" + PairsText(*checker_, goal) + ")");
  }
  const double resolution = settings_.edge_resolution;
  const int n = size();
  const int source = n, target = n + 1;
  auto config = [&](int node) -> const Eigen::VectorXd& {
    return node < n ? milestones_[node] : (node == source ? start : goal);
  };

  // query nodes: start = n, goal = n + 1, joined to their k nearest milestones and to each
  // other. These edges are checked lazily, in the direction a path runs (start -> m -> goal),
  // when a shortest path first uses one: the result equals checking them all up front
  struct QueryEdge {
    int node;
    double cost;  // rad
    int id;       // into `status`
  };
  std::vector<std::vector<QueryEdge>> extra(n + 2);
  std::vector<char> status;  // per query edge: 0 unchecked, 1 valid, 2 invalid
  auto add_extra = [&](int a, int b) {
    const double cost = (config(a) - config(b)).norm();
    const int id = static_cast<int>(status.size());
    status.push_back(0);
    extra[a].push_back({b, cost, id});
    extra[b].push_back({a, cost, id});
  };
  add_extra(source, target);
  for (const int node : {source, target}) {
    const Eigen::VectorXd& q = config(node);
    std::vector<std::pair<double, int>> nearest(n);
    for (int i = 0; i < n; ++i) nearest[i] = {(milestones_[i] - q).squaredNorm(), i};
    const int k = std::min(n, settings_.neighbors);
    std::partial_sort(nearest.begin(), nearest.begin() + k, nearest.end());
    for (int j = 0; j < k; ++j) add_extra(node, nearest[j].second);
  }
  auto query_edge = [&](int u, int v) {
    for (const QueryEdge& e : extra[u]) {
      if (e.node == v) return e.id;
    }
    return -1;
  };

  // dijkstra from `from` to the goal avoiding banned nodes and edges and edges known invalid;
  // node list, empty when there is none
  using EdgeKey = std::pair<int, int>;
  auto key = [](int a, int b) { return a < b ? EdgeKey(a, b) : EdgeKey(b, a); };
  auto dijkstra = [&](int from, const std::vector<char>& banned_node,
                      const std::set<EdgeKey>& banned_edges) {
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> dist(n + 2, inf);
    std::vector<int> prev(n + 2, -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
    dist[from] = 0;
    open.push({0.0, from});
    auto relax = [&](int u, double du, int v, double cost) {
      if (banned_node[v] || (!banned_edges.empty() && banned_edges.count(key(u, v)))) return;
      const double dv = du + cost;
      if (dv < dist[v]) {
        dist[v] = dv;
        prev[v] = u;
        open.push({dv, v});
      }
    };
    while (!open.empty()) {
      const auto [du, u] = open.top();
      open.pop();
      if (du > dist[u]) continue;
      if (u == target) break;
      if (u < n) {
        for (const Neighbor& e : adjacency_[u]) relax(u, du, e.node, e.cost);
      }
      for (const QueryEdge& e : extra[u]) {
        if (status[e.id] != 2) relax(u, du, e.node, e.cost);
      }
    }
    std::vector<int> nodes;
    if (dist[target] == inf) return nodes;
    for (int v = target; v != -1; v = prev[v]) nodes.push_back(v);
    std::reverse(nodes.begin(), nodes.end());
    return nodes;
  };
  // the shortest path whose query edges all pass CheckEdge
  auto shortest = [&](int from, const std::vector<char>& banned_node,
                      const std::set<EdgeKey>& banned_edges) {
    for (;;) {
      std::vector<int> nodes = dijkstra(from, banned_node, banned_edges);
      bool valid = true;
      for (size_t i = 0; i + 1 < nodes.size(); ++i) {
        const int u = nodes[i], v = nodes[i + 1];
        if (u < n && v < n) continue;
        char& known = status[query_edge(u, v)];
        if (known == 0) known = checker_->CheckEdge(config(u), config(v), resolution).valid ? 1 : 2;
        valid = valid && known == 1;
      }
      if (valid) return nodes;  // also when empty
    }
  };
  auto length = [&](const std::vector<int>& nodes) {
    double total = 0;
    for (size_t i = 1; i < nodes.size(); ++i)
      total += (config(nodes[i]) - config(nodes[i - 1])).norm();
    return total;
  };

  // yen's k shortest loopless paths
  std::vector<std::vector<int>> found;
  std::vector<std::pair<double, std::vector<int>>> candidates;
  {
    std::vector<int> first = shortest(source, std::vector<char>(n + 2, 0), {});
    if (first.empty()) return {};
    found.push_back(std::move(first));
  }
  while (static_cast<int>(found.size()) < max_paths) {
    const std::vector<int>& last = found.back();
    for (size_t i = 0; i + 1 < last.size(); ++i) {
      std::set<EdgeKey> banned_edges;
      for (const std::vector<int>& p : found) {
        if (p.size() > i + 1 && std::equal(last.begin(), last.begin() + i + 1, p.begin())) {
          banned_edges.insert(key(p[i], p[i + 1]));
        }
      }
      std::vector<char> banned_node(n + 2, 0);
      for (size_t j = 0; j < i; ++j) banned_node[last[j]] = 1;
      const std::vector<int> spur = shortest(last[i], banned_node, banned_edges);
      if (spur.empty()) continue;
      std::vector<int> path(last.begin(), last.begin() + i);
      path.insert(path.end(), spur.begin(), spur.end());
      const bool known = std::find(found.begin(), found.end(), path) != found.end() ||
                         std::any_of(candidates.begin(), candidates.end(),
                                     [&](const auto& c) { return c.second == path; });
      if (!known) candidates.emplace_back(length(path), std::move(path));
    }
    if (candidates.empty()) break;
    // shortest candidate; ties by node sequence, so the choice is deterministic
    auto best = std::min_element(candidates.begin(), candidates.end());
    found.push_back(std::move(best->second));
    candidates.erase(best);
  }

  std::vector<Path> paths;
  for (const std::vector<int>& nodes : found) {
    Path path{start};
    for (size_t i = 1; i + 1 < nodes.size(); ++i) {
      // a milestone that coincides with its predecessor or the goal adds nothing
      const Eigen::VectorXd& q = config(nodes[i]);
      if (q != path.back() && q != goal) path.push_back(q);
    }
    path.push_back(goal);
    if (std::find(paths.begin(), paths.end(), path) == paths.end())
      paths.push_back(std::move(path));
  }
  return paths;
}

}  // namespace pchekov
