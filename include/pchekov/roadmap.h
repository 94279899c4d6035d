// A sparse roadmap over the planning arm's joints, built with OMPL, saved and reloaded.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/path.h"

namespace pchekov {

struct RoadmapSettings {
  int nodes = 1000;               // collision-free milestones to sample
  int neighbors = 10;             // nearest milestones each new one tries to connect to
  double edge_resolution = 0.01;  // edge check resolution: max motion of any arm point (m)
  unsigned seed = 1;              // sampling seed; same seed, same roadmap
};

// An undirected graph of collision-free configurations whose edges pass the edge check. The
// roadmap keeps a pointer to the checker it was built or loaded with: that checker (and its
// Robot) must outlive the roadmap and its copies. Copyable; const methods are thread-safe.
class Roadmap {
 public:
  // Samples and connects a roadmap in the checker's scene (OMPL PRM, single-threaded): exactly
  // settings.nodes milestones drawn uniformly within the joint limits from a generator seeded with
  // settings.seed, each connected to its settings.neighbors nearest earlier milestones by edges
  // that pass CheckEdge at settings.edge_resolution. Deterministic for a given seed, whatever else
  // runs in the process. Throws pchekov::Error for settings out of range (nodes < 1,
  // neighbors < 1, edge_resolution not > 0) and when the scene's free space is so small that
  // settings.nodes free configurations cannot be found.
  static Roadmap Build(const CollisionChecker& checker, const RoadmapSettings& settings);

  // A roadmap of given milestones (each dof x 1, rad) and edges (pairs of milestone indices),
  // e.g. grown by another planner to compare with Build(). The edges are taken as valid (not
  // checked with CheckEdge). Throws pchekov::Error for a milestone of the wrong size or an edge
  // whose indices are out of range or equal.
  static Roadmap FromGraph(const CollisionChecker& checker, const RoadmapSettings& settings,
                           std::vector<Eigen::VectorXd> milestones,
                           std::vector<std::pair<int, int>> edges);

  // Reads a roadmap saved by Save(). Throws pchekov::Error naming the file when it is missing,
  // corrupt, of another format version, or was built for another scene file (by content hash),
  // arm or settings.
  static Roadmap Load(const std::string& path, const CollisionChecker& checker,
                      const RoadmapSettings& settings);

  // Load() from the cache file for this scene and settings when it exists and matches; else
  // Build() and Save() it there (a corrupt or mismatched cache file is rebuilt, with a warning;
  // a cache that cannot be written is also only a warning). The key hashes the compiled model (so
  // included files count) and the settings, so an edited scene is never served a stale roadmap.
  static Roadmap LoadOrBuild(const CollisionChecker& checker, const RoadmapSettings& settings,
                             const std::string& cache_dir);
  // cache_dir + "/roadmap-<arm>-<model hash hex>-<settings hash hex>.json"; creates cache_dir
  // when it is missing. Throws pchekov::Error for an empty cache_dir.
  static std::string CachePath(const CollisionChecker& checker, const RoadmapSettings& settings,
                               const std::string& cache_dir);

  // Writes the roadmap atomically (JSON, format version 1). Throws pchekov::Error naming the path
  // when it cannot be written.
  void Save(const std::string& path) const;

  // Up to `max_paths` distinct seed paths from start to goal, shortest first: start and goal are
  // joined to their nearest milestones reachable by a valid edge, then shortest paths through
  // the graph (each later path avoids at least one edge of the earlier ones). Empty when start
  // and goal are in different components. start and goal must be collision-free.
  // Details: start and goal each try their settings.neighbors nearest milestones; when the
  // straight segment start -> goal passes CheckEdge it is the first path. Later paths are Yen's
  // k shortest loopless paths (by joint-space length, rad), so none is shorter than an earlier
  // one. Every path begins exactly at start, ends exactly at goal, and each of its segments
  // passes CheckEdge. Throws pchekov::Error when start or goal is invalid (size, limits), in
  // collision, or max_paths < 1. Thread-safe.
  std::vector<Path> Query(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                          int max_paths = 2) const;

  int size() const;        // milestones
  int edge_count() const;  // edges

  // The milestones (each dof x 1, rad), in the order they were sampled.
  const std::vector<Eigen::VectorXd>& milestones() const;
  // The edges as pairs of milestone indices (i < j), sorted; each is a straight joint-space
  // segment that passed CollisionChecker::CheckEdge at settings.edge_resolution.
  const std::vector<std::pair<int, int>>& edges() const;

 private:
  struct Neighbor {
    int node;     // milestone index
    double cost;  // joint-space Euclidean length of the edge (rad)
  };

  Roadmap(const CollisionChecker& checker, const RoadmapSettings& settings,
          std::vector<Eigen::VectorXd> milestones, std::vector<std::pair<int, int>> edges);

  const CollisionChecker* checker_;  // not owned; must outlive the roadmap
  RoadmapSettings settings_;
  std::vector<Eigen::VectorXd> milestones_;       // (size) each dof x 1, rad
  std::vector<std::pair<int, int>> edges_;        // i < j, sorted
  std::vector<std::vector<Neighbor>> adjacency_;  // (size) each sorted by node
};

}  // namespace pchekov
