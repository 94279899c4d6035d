#include "pchekov/risk.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <tuple>
#include <utility>

#include "parallel.h"
#include "pchekov/error.h"
#include "pchekov/quadrature.h"
#include "timing.h"

namespace pchekov {
namespace {

// a state counts as proven free only when its displacement bound is this far below the
// clearance (m): guards against rounding differences between the margin and margin-0 models
constexpr double kClearanceSafety = 1e-6;
// largest point set (nodes or samples) one estimate may use
constexpr long kMaxPoints = 1000000;
// most threads a context may ask for
constexpr int kMaxThreads = 1024;
// nominal sweep (m) between consecutive clearance centres along a segment
constexpr double kCenterSpacing = 0.02;
// most straight pieces a segment's spline is split into
constexpr int kMaxPieces = 16;
// most straight pieces one control step of a sampled whole motion is split into
constexpr int kMaxStepPieces = 64;
// most inputs a QMC point takes from the Sobol sequence (SobolPoints' limit); the rest are random
constexpr int kMaxSobolInputs = 1000;

// sigma = L L^T with L lower triangular; columns of zero-variance directions are zero
struct Factor {
  Eigen::MatrixXd L;  // (dof x dof)
  unsigned mask = 0;  // bit k set: column k of L is nonzero
};

// validates a covariance and factors it by an unpivoted semi-definite cholesky, which (unlike
// an eigen-decomposition or a pivoted LDLT) is continuous in the covariance: consecutive
// waypoints' factors map the same standard normal point to nearby deviations
Factor FactorCovariance(const Eigen::MatrixXd& covariance, int dof, const std::string& what) {
  if (covariance.rows() != dof || covariance.cols() != dof) {
    throw Error(fmt::format("{} must be {} x {}, got {} x {}", what, dof, dof, covariance.rows(),
                            covariance.cols()));
  }
  if (!covariance.allFinite()) throw Error(what + " has a non-finite entry");
  const double largest = covariance.cwiseAbs().maxCoeff();
  const double asymmetry = (covariance - covariance.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > 1e-9 * largest) {
    throw Error(
        fmt::format("{} is not symmetric: largest |S - S^T| entry {:g} against largest "
                    "|S| entry {:g}",
                    what, asymmetry, largest));
  }
  const Eigen::MatrixXd s = 0.5 * (covariance + covariance.transpose());
  Factor f;
  f.L = Eigen::MatrixXd::Zero(dof, dof);
  const double scale = s.diagonal().maxCoeff();
  if (largest == 0) return f;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(s, Eigen::EigenvaluesOnly);
  const double lowest = eigen.eigenvalues()[0];
  const double highest = eigen.eigenvalues()[dof - 1];
  if (!(scale > 0) || lowest < -1e-9 * highest) {
    throw Error(
        fmt::format("{} is not positive semi-definite: smallest eigenvalue {:g}, largest {:g}",
                    what, lowest, highest));
  }
  // semi-definite cholesky: a pivot at rounding level makes a zero column
  for (int k = 0; k < dof; ++k) {
    const double pivot = s(k, k) - f.L.row(k).head(k).squaredNorm();
    if (pivot <= 1e-13 * scale) continue;
    f.L(k, k) = std::sqrt(pivot);
    for (int i = k + 1; i < dof; ++i) {
      f.L(i, k) = (s(i, k) - f.L.row(i).head(k).dot(f.L.row(k).head(k))) / f.L(k, k);
    }
    f.mask |= 1u << k;
  }
  const double residual = (f.L * f.L.transpose() - s).cwiseAbs().maxCoeff();
  if (residual > 1e-6 * scale) {
    throw Error(
        fmt::format("{} is not positive semi-definite: its cholesky factor misses it by "
                    "{:g} (largest variance {:g})",
                    what, residual, scale));
  }
  return f;
}

void ValidateSettings(const RiskSettings& s, int dof, const std::string& caller) {
  if (s.nodes < 1 || s.nodes > 20) {
    throw Error(fmt::format("{}: settings.nodes must be in 1..20, got {}", caller, s.nodes));
  }
  if (s.samples < 0 || s.samples > kMaxPoints) {
    throw Error(fmt::format("{}: settings.samples must be in 0..{}, got {}", caller, kMaxPoints,
                            s.samples));
  }
  if (!(s.edge_resolution > 0) || !std::isfinite(s.edge_resolution)) {
    throw Error(fmt::format("{}: settings.edge_resolution must be finite and > 0 m, got {:g}",
                            caller, s.edge_resolution));
  }
  if (dof > 30) throw Error(fmt::format("{}: at most 30 joints, got {}", caller, dof));
  if (s.estimator != RiskEstimator::kGaussHermite && s.samples == 0 &&
      std::pow(static_cast<double>(s.nodes), dof) > kMaxPoints) {
    throw Error(
        fmt::format("{}: settings.samples = 0 means nodes^dof = {}^{} samples, more than {}",
                    caller, s.nodes, dof, kMaxPoints));
  }
}

int Popcount(unsigned mask) { return __builtin_popcount(mask); }

// standard normal points with weights for the directions in `mask` (the others are 0 for
// gauss-hermite; for monte carlo every point is a full draw, since zero columns of L ignore
// them)
struct PointSet {
  unsigned mask = 0;
  Eigen::MatrixXd y;      // (dof x N)
  Eigen::MatrixXd obstacle;  // (obstacle inputs x N) each point's obstacle draw; 0 rows: none
  std::vector<double> w;  // (N), summing to 1
  int size() const { return static_cast<int>(w.size()); }
};

class PointCache {
 public:
  // `obstacles`: the standard normal inputs of one obstacle draw, sampled with each point
  PointCache(const RiskSettings& s, int dof, int obstacles, const std::string& caller)
      : settings_(s), dof_(dof), obstacles_(obstacles), caller_(caller) {
    if (s.estimator == RiskEstimator::kGaussHermite) rule_ = GaussHermite(s.nodes);
    if (s.estimator == RiskEstimator::kGaussHermite && obstacles > 0) {
      throw Error(caller + ": the gauss-hermite grid does not integrate over the scene's "
                  "uncertain obstacles; use settings.estimator mc or qmc");
    }
  }

  const PointSet& Get(unsigned mask) {
    // monte carlo: one set for every non-empty mask, and for every mask with obstacles
    const bool grid = settings_.estimator == RiskEstimator::kGaussHermite;
    const unsigned key = grid || (mask == 0 && obstacles_ == 0) ? mask : ~0u;
    auto it = sets_.find(key);
    if (it != sets_.end()) return it->second;
    PointSet& p = sets_[key];
    p.mask = mask;
    if (key == 0) {
      p.y = Eigen::MatrixXd::Zero(dof_, 1);
      p.w = {1.0};
    } else if (grid) {
      const int n = settings_.nodes, dims = Popcount(mask);
      if (std::pow(static_cast<double>(n), dims) > kMaxPoints) {
        throw Error(fmt::format("{}: the Gauss-Hermite grid of {}^{} nodes exceeds {}", caller_, n,
                                dims, kMaxPoints));
      }
      long count = 1;
      for (int k = 0; k < dims; ++k) count *= n;
      p.y = Eigen::MatrixXd::Zero(dof_, count);
      p.w.assign(count, 1.0);
      // index j: digits over the mask's directions in ascending order, the first fastest
      for (long j = 0; j < count; ++j) {
        long rest = j;
        for (int k = 0; k < dof_; ++k) {
          if (!(mask >> k & 1u)) continue;
          const int digit = static_cast<int>(rest % n);
          rest /= n;
          p.y(k, j) = rule_.nodes[digit];
          p.w[j] *= rule_.weights[digit];
        }
      }
    } else {
      // the obstacle draw takes the dimensions after the joints'
      const long count = SamplePoints(settings_, dof_);
      const int dims = dof_ + obstacles_;
      p.y = settings_.estimator == RiskEstimator::kMonteCarlo
                ? RandomNormalPoints(dims, static_cast<int>(count), settings_.seed)
                : SobolNormalPoints(dims, static_cast<int>(count), settings_.seed);
      if (obstacles_ > 0) {
        p.obstacle = p.y.bottomRows(obstacles_);
        p.y.conservativeResize(dof_, Eigen::NoChange);
      }
      p.w.assign(count, 1.0 / count);
    }
    return p;
  }

  // index in Get(to) of the point of Get(from) with the same deviation; `to` is a subset of
  // `from`
  long Project(long j, unsigned from, unsigned to) const {
    if (settings_.estimator != RiskEstimator::kGaussHermite && obstacles_ > 0) return j;
    if (to == 0) return 0;
    if (settings_.estimator != RiskEstimator::kGaussHermite) return j;
    const int n = settings_.nodes;
    long out = 0, stride = 1;
    for (int k = 0; k < dof_; ++k) {
      if (!(from >> k & 1u)) continue;
      const long digit = j % n;
      j /= n;
      if (to >> k & 1u) {
        out += digit * stride;
        stride *= n;
      }
    }
    return out;
  }

 private:
  const RiskSettings& settings_;
  int dof_;
  int obstacles_;
  std::string caller_;
  GaussHermiteRule rule_;
  std::map<unsigned, PointSet> sets_;
};

// what one thread checked, queried and timed; on a cache line of its own, so that threads
// counting in the hot path do not contend
struct alignas(64) Tally {
  long checks = 0, skipped = 0, queries = 0, center_queries = 0;
  long query_ns = 0;  // inside the checks and queries
  double query_seconds() const { return 1e-9 * static_cast<double>(query_ns); }
};

// per-thread scratch of internal::ParallelFor: an mjData, buffers (kept across nodes, so the
// hot path does not allocate), its tally
struct Worker {
  Worker(CollisionChecker::DataLease lease, int dof)
      : d(std::move(lease)), q(dof), a(dof), zero(Eigen::VectorXd::Zero(dof)) {}

  CollisionChecker::DataLease d;  // the checker's: estimates reuse them
  Eigen::VectorXd q, a;
  Eigen::VectorXd zero;  // (dof) zeros
  ObstacleShift shift;   // the uncertain obstacles' pose of the node or motion being checked
  Eigen::VectorXd y, dev0, dev1, u;       // a segment node's point, deviations, a piece's motion
  std::vector<Eigen::VectorXd> boundary;  // a segment node's polyline
  Tally* tally = nullptr;
};

// a nominal configuration, its distance query bound (m) and what the query proves around it
struct Center {
  Eigen::VectorXd q;  // (dof)
  double query = 0;
  CollisionChecker::FreeRegion region;
};

// the nominal spline of one segment as straight pieces, and the clearance centres along it
struct Segment {
  int t = 0;                       // from waypoint t to t + 1
  unsigned mask = 0;               // union of both waypoints' masks
  std::vector<double> s;           // (P + 1) piece boundaries in [0, 1]
  std::vector<Eigen::VectorXd> n;  // (P + 1) nominal configurations at s
  std::vector<int> centers;        // indices into the centre list, in order along the segment
  std::vector<double> center_s;    // their positions in [0, 1]
};

// a node state at segment position s is tried against this many clearance centres on either
// side of s: farther ones sit a sweep of more than kCenterSpacing away and almost never cover it
constexpr int kCenterWindow = 2;

Segment MakeSegment(const CollisionChecker& checker, const Trajectory& trajectory, int t,
                    double resolution) {
  const Eigen::VectorXd& radii = checker.sweep_radii();
  Segment seg;
  seg.t = t;
  auto nominal = [&](double s) -> Eigen::VectorXd {
    if (s <= 0) return trajectory.q[t];
    if (s >= 1) return trajectory.q[t + 1];
    return Sample(trajectory, (t + s) * trajectory.dt).q;
  };
  // fewest pieces whose chords stay within half the edge resolution of the spline (sweep
  // bound, checked at interior samples of each piece)
  for (int pieces = 1;; ++pieces) {
    seg.s.clear();
    seg.n.clear();
    for (int k = 0; k <= pieces; ++k) {
      seg.s.push_back(static_cast<double>(k) / pieces);
      seg.n.push_back(nominal(seg.s.back()));
    }
    double deviation = 0;
    for (int k = 0; k < pieces; ++k) {
      for (int i = 1; i < 8; ++i) {
        const double u = i / 8.0;
        const Eigen::VectorXd chord = seg.n[k] + u * (seg.n[k + 1] - seg.n[k]);
        const Eigen::VectorXd spline = nominal(seg.s[k] + u / pieces);
        deviation = std::max(deviation, radii.dot((spline - chord).cwiseAbs()));
      }
    }
    if (deviation <= 0.5 * resolution || pieces == kMaxPieces) break;
  }
  return seg;
}

}  // namespace

std::string ToString(RiskEstimator estimator) {
  switch (estimator) {
    case RiskEstimator::kGaussHermite:
      return "gh";
    case RiskEstimator::kMonteCarlo:
      return "mc";
    case RiskEstimator::kQuasiMonteCarlo:
      return "qmc";
  }
  return "unknown";
}

RiskEstimator RiskEstimatorFromString(const std::string& name) {
  if (name == "gh") return RiskEstimator::kGaussHermite;
  if (name == "mc") return RiskEstimator::kMonteCarlo;
  if (name == "qmc") return RiskEstimator::kQuasiMonteCarlo;
  throw Error("RiskEstimatorFromString: unknown estimator '" + name + "' (gh, mc or qmc)");
}

std::string ToString(RiskMode mode) {
  switch (mode) {
    case RiskMode::kDiscrete:
      return "discrete";
    case RiskMode::kContinuous:
      return "continuous";
  }
  return "unknown";
}

RiskMode RiskModeFromString(const std::string& name) {
  if (name == "discrete") return RiskMode::kDiscrete;
  if (name == "continuous") return RiskMode::kContinuous;
  throw Error("RiskModeFromString: unknown mode '" + name + "' (discrete or continuous)");
}

long SamplePoints(const RiskSettings& settings, int dof) {
  const bool sampled = settings.estimator != RiskEstimator::kGaussHermite;
  if (sampled && settings.samples > 0) return settings.samples;
  return std::lround(std::pow(static_cast<double>(settings.nodes), dof));
}

namespace {

// the context asks for a thread count the estimators take
void ValidateThreads(const Context& context, const std::string& caller) {
  if (context.threads < 0 || context.threads > kMaxThreads) {
    throw Error(fmt::format("{}: context.threads must be in 0..{}, got {}", caller, kMaxThreads,
                            context.threads));
  }
}

// the trajectory and covariances an estimate needs: sizes, finite waypoints, and for segments
// the velocities and dt of the nominal spline
void ValidateTrajectory(const Trajectory& trajectory,
                        const std::vector<Eigen::MatrixXd>& covariances, int dof, bool segments,
                        const std::string& caller) {
  const int T = trajectory.size();
  if (T < 1) throw Error(caller + ": trajectory has no waypoints");
  if (static_cast<int>(covariances.size()) != T) {
    throw Error(fmt::format("{}: {} waypoints but {} covariances", caller, T, covariances.size()));
  }
  for (int t = 0; t < T; ++t) {
    if (trajectory.q[t].size() != dof || !trajectory.q[t].allFinite()) {
      throw Error(fmt::format("{}: waypoint {} must be {} finite joint positions, got size {}",
                              caller, t, dof, trajectory.q[t].size()));
    }
  }
  if (segments && T >= 2) {
    if (static_cast<int>(trajectory.qd.size()) != T || !(trajectory.dt > 0) ||
        !std::isfinite(trajectory.dt)) {
      throw Error(
          fmt::format("{}: continuous mode needs the trajectory's velocities ({} for {} "
                      "waypoints) and dt > 0 (got {:g})",
                      caller, trajectory.qd.size(), T, trajectory.dt));
    }
  }
}

// One estimate: every waypoint's and segment's standard normal points mapped through the
// covariance factors, the clearance centres that prove nodes free, which nodes collide, and
// the weighted sums. Nodes are checked in parallel and written by index.
class RiskIntegral {
 public:
  RiskIntegral(const CollisionChecker& checker, const Trajectory& trajectory,
               const std::vector<Eigen::MatrixXd>& covariances, const RiskSettings& settings,
               bool segments, const std::string& caller, const Context& context)
      : checker_(checker),
        trajectory_(trajectory),
        settings_(settings),
        segments_(segments),
        T_(trajectory.size()),
        radii_(checker.sweep_radii()),
        threads_(internal::ThreadCount(context.threads, kMaxThreads)),
        stop_(context.stop),
        caller_(caller),
        worker_([this] { return MakeWorker(); }),
        points_(settings, checker.robot().dof(), checker.obstacle_inputs(), caller) {
    const int dof = checker.robot().dof();
    for (int t = 0; t < T_; ++t) {
      factors_.push_back(
          FactorCovariance(covariances[t], dof, fmt::format("{}: covariance {}", caller, t)));
    }
    wp_points_.resize(T_);
    for (int t = 0; t < T_; ++t) wp_points_[t] = &points_.Get(factors_[t].mask);
    if (segments) {
      for (int t = 0; t + 1 < T_; ++t) {
        segs_.push_back(MakeSegment(checker, trajectory, t, settings.edge_resolution));
        segs_.back().mask = factors_[t].mask | factors_[t + 1].mask;
      }
    }
    seg_points_.resize(segs_.size());
    for (size_t k = 0; k < segs_.size(); ++k) seg_points_[k] = &points_.Get(segs_[k].mask);
  }

  void PlaceClearanceCenters(bool full_reach = false);
  void CheckWaypointNodes();
  void CheckSegmentNodes();
  TrajectoryRisk Sums() const;
  // whole-motion samples: which of the deviation draws (columns of z) collide
  std::vector<char> CheckMotionSamples(const LqgResult& lqg, const Eigen::MatrixXd& z);
  // the threads' tallies summed (after the parallel work)
  Tally Total() const;

 private:
  void PlaceSegmentCenters(Segment& seg, double max_query);
  bool WaypointNodeCollides(long i, Worker& w);
  bool SegmentNodeCollides(long i, Worker& w);
  bool PiecesCollide(const std::vector<Eigen::VectorXd>& boundary, Worker& w);
  void SetShift(const PointSet& p, long j, Worker& w) const;
  bool WalkCollides(const Segment& seg, const std::vector<Eigen::VectorXd>& boundary,
                    const std::vector<double>& boundary_s, Worker& w);
  double CentersStep(const Segment& seg, const std::vector<double>& boundary_s, int b, double s,
                     const Eigen::VectorXd& u, double spacing, double step, Worker& w) const;
  bool MotionCollides(const LqgResult& lqg, const Eigen::MatrixXd& y, Worker& w);
  void MotionPolyline(const LqgResult& lqg, const Eigen::MatrixXd& y, int t,
                      std::vector<Eigen::VectorXd>& boundary,
                      std::vector<double>& boundary_s) const;

  const CollisionChecker& checker_;
  const Trajectory& trajectory_;
  const RiskSettings& settings_;
  const bool segments_;
  const int T_;
  const Eigen::VectorXd& radii_;
  const int threads_;
  const Termination stop_;
  const std::string caller_;
  const std::function<Worker()> worker_;  // a thread's scratch
  std::vector<Factor> factors_;  // (T)
  PointCache points_;
  std::vector<const PointSet*> wp_points_;   // (T)
  std::vector<Segment> segs_;                // (T - 1) with segments_, else none
  std::vector<const PointSet*> seg_points_;  // per segment
  std::vector<Center> centers_;  // every waypoint mean, then nominal states along the segments
  std::vector<long> wp_offset_, seg_offset_;  // first node of each waypoint and segment
  std::vector<char> wp_hit_, seg_hit_;        // per node
  std::vector<Eigen::VectorXd> step_q_, step_qd_;  // whole motion: nominal state per control step
  std::mutex tallies_mutex_;
  std::deque<Tally> tallies_;  // one per worker made (a deque: their addresses stay put)

  // a thread's worker, with a new tally
  Worker MakeWorker() {
    Worker w(checker_.BorrowData(), checker_.robot().dof());
    std::lock_guard<std::mutex> lock(tallies_mutex_);
    w.tally = &tallies_.emplace_back();
    return w;
  }
  // query(), its time added to w's tally
  template <typename Query>
  static auto Timed(Worker& w, Query&& query) {
    const auto start = Clock::now();
    auto result = query();
    w.tally->query_ns +=
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - start).count();
    return result;
  }
};

// clearance centres: every waypoint mean, and nominal states along each segment, each with
// its distance query; a waypoint's looks as far as its nodes reach, or with `full_reach` as
// far as the segments' centres
void RiskIntegral::PlaceClearanceCenters(bool full_reach) {
  const double max_query = checker_.settings().max_query_distance;
  for (int t = 0; t < T_; ++t) {
    const PointSet& p = *wp_points_[t];
    const double reach =
        full_reach
            ? max_query
            : (radii_.asDiagonal() * (factors_[t].L * p.y).cwiseAbs()).colwise().sum().maxCoeff();
    centers_.push_back({trajectory_.q[t], std::min(max_query, reach + kClearanceSafety), {}});
  }
  for (Segment& seg : segs_) PlaceSegmentCenters(seg, max_query);
  auto query = [&](Worker& w, long i) {
    stop_.Check(caller_);
    centers_[i].region =
        Timed(w, [&] { return checker_.Clearance(w.d.get(), centers_[i].q, centers_[i].query); });
    ++w.tally->queries;
    ++w.tally->center_queries;
  };
  internal::ParallelFor(static_cast<long>(centers_.size()), threads_, 1, worker_, query);
}

// centres spaced at most kCenterSpacing of nominal sweep apart along the pieces, between the
// centres of the segment's two waypoints
void RiskIntegral::PlaceSegmentCenters(Segment& seg, double max_query) {
  const int P = static_cast<int>(seg.s.size()) - 1;
  seg.centers = {seg.t};
  seg.center_s = {0.0};
  for (int k = 0; k < P; ++k) {
    const double sweep = radii_.dot((seg.n[k + 1] - seg.n[k]).cwiseAbs());
    const int parts = std::max(1, static_cast<int>(std::ceil(sweep / kCenterSpacing)));
    for (int i = (k == 0 ? 1 : 0); i < parts; ++i) {
      const double u = static_cast<double>(i) / parts;
      seg.centers.push_back(static_cast<int>(centers_.size()));
      seg.center_s.push_back(seg.s[k] + u * (seg.s[k + 1] - seg.s[k]));
      centers_.push_back({seg.n[k] + u * (seg.n[k + 1] - seg.n[k]), max_query, {}});
    }
  }
  seg.centers.push_back(seg.t + 1);
  seg.center_s.push_back(1.0);
}

// waypoint nodes: c(q) at mean + L y
void RiskIntegral::CheckWaypointNodes() {
  wp_offset_.assign(T_ + 1, 0);
  for (int t = 0; t < T_; ++t) wp_offset_[t + 1] = wp_offset_[t] + wp_points_[t]->size();
  wp_hit_.assign(wp_offset_[T_], 0);
  internal::ParallelFor(wp_offset_[T_], threads_, 16, worker_,
                        [&](Worker& w, long i) {
                          stop_.Check(caller_);
                          wp_hit_[i] = WaypointNodeCollides(i, w);
                        });
}

// node i of its waypoint, unless the waypoint's centre proves it free
bool RiskIntegral::WaypointNodeCollides(long i, Worker& w) {
  const int t = static_cast<int>(std::upper_bound(wp_offset_.begin(), wp_offset_.end(), i) -
                                 wp_offset_.begin()) - 1;
  const long j = i - wp_offset_[t];
  w.q.noalias() = factors_[t].L * wp_points_[t]->y.col(j);
  SetShift(*wp_points_[t], j, w);
  if (settings_.shortcut &&
      checker_.FreeStep(centers_[t].region, w.q, w.zero, 0, w.shift.motion) > 0) {
    ++w.tally->skipped;
    return false;
  }
  w.q += trajectory_.q[t];
  ++w.tally->checks;
  return Timed(w, [&] { return checker_.InCollision(w.d.get(), w.q, w.shift); });
}

// point j's obstacle draw into w.shift (the nominal scene when there is none)
void RiskIntegral::SetShift(const PointSet& p, long j, Worker& w) const {
  if (p.obstacle.rows() == 0) return;
  w.shift = checker_.ObstacleShiftFor(p.obstacle.col(j).data());
}

// segment nodes: the polyline through the pieces
void RiskIntegral::CheckSegmentNodes() {
  seg_offset_.assign(segs_.size() + 1, 0);
  for (size_t k = 0; k < segs_.size(); ++k) {
    seg_offset_[k + 1] = seg_offset_[k] + seg_points_[k]->size();
  }
  seg_hit_.assign(seg_offset_.back(), 0);
  internal::ParallelFor(seg_offset_.back(), threads_, 4, worker_,
                        [&](Worker& w, long i) {
                          stop_.Check(caller_);
                          seg_hit_[i] = SegmentNodeCollides(i, w);
                        });
}

// node i's polyline n(s) + (1 - s) L_t y + s L_{t+1} y through the segment's pieces
bool RiskIntegral::SegmentNodeCollides(long i, Worker& w) {
  const int k = static_cast<int>(std::upper_bound(seg_offset_.begin(), seg_offset_.end(), i) -
                                 seg_offset_.begin()) - 1;
  const Segment& seg = segs_[k];
  const long j = i - seg_offset_[k];
  const int t = seg.t;
  w.y = seg_points_[k]->y.col(j);
  SetShift(*seg_points_[k], j, w);
  w.dev0 = factors_[t].L * w.y;
  w.dev1 = factors_[t + 1].L * w.y;
  const int P = static_cast<int>(seg.s.size()) - 1;
  std::vector<Eigen::VectorXd>& boundary = w.boundary;
  boundary.resize(P + 1);
  for (int b = 0; b <= P; ++b) {
    boundary[b] = seg.n[b] + (1 - seg.s[b]) * w.dev0 + seg.s[b] * w.dev1;
  }
  if (!settings_.shortcut) return PiecesCollide(boundary, w);
  // both end states are waypoint nodes, already known
  const long i0 = wp_offset_[t] + points_.Project(j, seg.mask, factors_[t].mask);
  const long i1 = wp_offset_[t + 1] + points_.Project(j, seg.mask, factors_[t + 1].mask);
  if (wp_hit_[i0] || wp_hit_[i1]) return true;
  return WalkCollides(seg, boundary, seg.s, w);
}

// the reference: each piece checked at CheckEdge's states
bool RiskIntegral::PiecesCollide(const std::vector<Eigen::VectorXd>& boundary, Worker& w) {
  for (size_t b = 0; b + 1 < boundary.size(); ++b) {
    const EdgeCheck e = Timed(w, [&] {
      return checker_.CheckEdge(boundary[b], boundary[b + 1], settings_.edge_resolution, w.shift);
    });
    w.tally->checks += e.states_checked;
    if (!e.valid) return true;
  }
  return false;
}

// Conservative advancement along each piece: CollisionChecker::FreeStep proves a stretch free
// from the clearance at its start; where that stretch is shorter than the edge resolution,
// states are checked at the resolution's spacing, as CheckEdge does.
bool RiskIntegral::WalkCollides(const Segment& seg, const std::vector<Eigen::VectorXd>& boundary,
                                const std::vector<double>& boundary_s, Worker& w) {
  const int P = static_cast<int>(boundary_s.size()) - 1;
  const double resolution = settings_.edge_resolution;
  long edge_states = 0, evaluated = 0;
  // the node's last clearance query: its proof may reach past the end of a piece into the next
  CollisionChecker::FreeRegion last;
  Eigen::VectorXd last_q;
  for (int b = 0; b < P; ++b) {
    w.u = boundary[b + 1] - boundary[b];
    const Eigen::VectorXd& u = w.u;
    const double sweep = radii_.dot(u.cwiseAbs());
    edge_states += checker_.EdgeStates(boundary[b], boundary[b + 1], resolution) - 1;
    const double spacing = sweep > 0 ? resolution / sweep : 1.0;
    // the state at s = 0 is waypoint node t (b = 0) or the previous piece's end, checked
    // here; the last piece ends at waypoint node t + 1, already known free
    for (double s = 0; s < 1;) {
      w.q = boundary[b] + s * u;
      double step = 0;  // fraction of the piece proven free from s on
      if (last_q.size()) {
        w.a = w.q - last_q;
        step = checker_.FreeStep(last, w.a, u);
      }
      step = CentersStep(seg, boundary_s, b, s, u, spacing, step, w);
      if (step < spacing) {
        ++evaluated;
        ++w.tally->queries;
        last = Timed(
            w, [&] { return checker_.Clearance(w.d.get(), w.q, kNodeQueryDistance, w.shift); });
        last_q = w.q;
        step = checker_.FreeStep(last, w.zero, u, step);
        if (last.min_distance <= kClearanceSafety && (b > 0 || s > 0)) {
          ++w.tally->checks;
          if (Timed(w, [&] { return checker_.InCollision(w.d.get(), w.q, w.shift); })) return true;
        }
      }
      s += std::max(step, spacing);
    }
  }
  w.tally->skipped += std::max(0L, edge_states - 1 - evaluated);
  return false;
}

// `step` raised by the clearance centres nearest to w.q's position along the segment (piece b
// of the polyline with boundaries at boundary_s), nearest first, until it reaches `spacing`
double RiskIntegral::CentersStep(const Segment& seg, const std::vector<double>& boundary_s, int b,
                                 double s, const Eigen::VectorXd& u, double spacing, double step,
                                 Worker& w) const {
  const double at = boundary_s[b] + s * (boundary_s[b + 1] - boundary_s[b]);
  const int above = static_cast<int>(
      std::upper_bound(seg.center_s.begin(), seg.center_s.end(), at) - seg.center_s.begin());
  const int count = static_cast<int>(seg.centers.size());
  for (int r = 0; r < 2 * kCenterWindow && step < spacing; ++r) {
    const int c = r % 2 == 0 ? above - 1 - r / 2 : above + r / 2;
    if (c < 0 || c >= count) continue;
    w.a = w.q - centers_[seg.centers[c]].q;
    step = checker_.FreeStep(centers_[seg.centers[c]].region, w.a, u, step, w.shift.motion);
  }
  return step;
}

Tally RiskIntegral::Total() const {
  Tally total;
  for (const Tally& t : tallies_) {
    total.checks += t.checks;
    total.skipped += t.skipped;
    total.queries += t.queries;
    total.center_queries += t.center_queries;
    total.query_ns += t.query_ns;
  }
  return total;
}

// the weighted sums of the colliding nodes, in a fixed order
TrajectoryRisk RiskIntegral::Sums() const {
  TrajectoryRisk risk;
  risk.waypoint.assign(T_, 0.0);
  for (int t = 0; t < T_; ++t) {
    const PointSet& p = *wp_points_[t];
    double sum = 0;
    for (long j = 0; j < p.size(); ++j) sum += wp_hit_[wp_offset_[t] + j] ? p.w[j] : 0.0;
    risk.waypoint[t] = sum;
  }
  for (size_t k = 0; k < segs_.size(); ++k) {
    const PointSet& p = *seg_points_[k];
    double sum = 0;
    for (long j = 0; j < p.size(); ++j) sum += seg_hit_[seg_offset_[k] + j] ? p.w[j] : 0.0;
    risk.segment.push_back(sum);
  }
  const std::vector<double>& terms = segments_ && T_ >= 2 ? risk.segment : risk.waypoint;
  for (double r : terms) risk.total += r;
  const Tally total = Total();
  risk.collision_checks = total.checks;
  risk.skipped_checks = total.skipped;
  risk.distance_queries = total.queries;
  risk.center_queries = total.center_queries;
  risk.query_seconds = total.query_seconds();
  return risk;
}

// whole-motion samples, in parallel, written by index
std::vector<char> RiskIntegral::CheckMotionSamples(const LqgResult& lqg, const Eigen::MatrixXd& z) {
  const int J = lqg.control_steps(), S = lqg.substeps;
  step_q_.resize(J);
  step_qd_.resize(J);
  for (int j = 0; j < J; ++j) {
    if (j % S == 0) {
      step_q_[j] = trajectory_.q[j / S];
      step_qd_[j] = trajectory_.qd[j / S];
    } else {
      const TrajectoryPoint p = Sample(trajectory_, j * (lqg.dt / S));
      step_q_[j] = p.q;
      step_qd_[j] = p.qd;
    }
  }
  std::vector<char> hit(z.cols(), 0);
  internal::ParallelFor(z.cols(), threads_, 1, worker_, [&](Worker& w, long i) {
    stop_.Check(caller_);
    // the obstacle draw takes the first inputs, kept along the whole motion
    const int obstacles = checker_.obstacle_inputs();
    if (obstacles > 0) w.shift = checker_.ObstacleShiftFor(z.col(i).data());
    hit[i] = MotionCollides(lqg, lqg.SampleDeviations(z.col(i).tail(z.rows() - obstacles)), w);
  });
  return hit;
}

// one sampled motion (y: SampleDeviations): its waypoint states, then its segments' polylines
bool RiskIntegral::MotionCollides(const LqgResult& lqg, const Eigen::MatrixXd& y, Worker& w) {
  const int dof = checker_.robot().dof();
  for (int t = 0; t < T_; ++t) {
    w.a = y.col(t * lqg.substeps).head(dof);
    if (settings_.shortcut &&
        checker_.FreeStep(centers_[t].region, w.a, w.zero, 0, w.shift.motion) > 0) {
      continue;
    }
    w.q = trajectory_.q[t] + w.a;
    ++w.tally->checks;
    if (Timed(w, [&] { return checker_.InCollision(w.d.get(), w.q, w.shift); })) return true;
  }
  std::vector<Eigen::VectorXd> boundary;
  std::vector<double> boundary_s;
  for (int t = 0; t + 1 < T_; ++t) {
    MotionPolyline(lqg, y, t, boundary, boundary_s);
    if (settings_.shortcut ? WalkCollides(segs_[t], boundary, boundary_s, w)
                           : PiecesCollide(boundary, w)) {
      return true;
    }
  }
  return false;
}

// segment t of a sampled motion as a polyline: per control step, the cubic hermite through its
// end states (nominal + deviation; the curve of LqgResult::DeviationAt) in the fewest equal
// pieces whose chords stay within edge_resolution / 2 of it (sweep bound of h^2 / 8 max |c''|,
// c'' linear over the step so largest at an end)
void RiskIntegral::MotionPolyline(const LqgResult& lqg, const Eigen::MatrixXd& y, int t,
                                  std::vector<Eigen::VectorXd>& boundary,
                                  std::vector<double>& boundary_s) const {
  const int S = lqg.substeps, dof = checker_.robot().dof();
  const double h = lqg.dt / S, tolerance = 0.5 * settings_.edge_resolution;
  boundary.clear();
  boundary_s.clear();
  for (int k = 0; k < S; ++k) {
    const int j = t * S + k;
    const Eigen::VectorXd qa = step_q_[j] + y.col(j).head(dof);
    const Eigen::VectorXd va = step_qd_[j] + y.col(j).segment(dof, dof);
    const Eigen::VectorXd qb = step_q_[j + 1] + y.col(j + 1).head(dof);
    const Eigen::VectorXd vb = step_qd_[j + 1] + y.col(j + 1).segment(dof, dof);
    const Eigen::VectorXd c0 = (6 * (qb - qa) - h * (4 * va + 2 * vb)) / (h * h);
    const Eigen::VectorXd c1 = (6 * (qa - qb) + h * (2 * va + 4 * vb)) / (h * h);
    const double bound = h * h / 8 * radii_.dot(c0.cwiseAbs().cwiseMax(c1.cwiseAbs()));
    const int pieces =
        std::clamp(static_cast<int>(std::ceil(std::sqrt(bound / tolerance))), 1, kMaxStepPieces);
    for (int i = 0; i < pieces; ++i) {
      const double r = static_cast<double>(i) / pieces;
      const double h00 = (1 + 2 * r) * (1 - r) * (1 - r), h10 = r * (1 - r) * (1 - r);
      const double h01 = r * r * (3 - 2 * r), h11 = r * r * (r - 1);
      boundary.push_back(h00 * qa + h10 * h * va + h01 * qb + h11 * h * vb);
      boundary_s.push_back((k + r) / S);
    }
  }
  boundary.push_back(step_q_[(t + 1) * S] + y.col((t + 1) * S).head(dof));
  boundary_s.push_back(1.0);
}

// the whole estimate: waypoint risks for every waypoint, segment risks when `segments`
TrajectoryRisk Estimate(const CollisionChecker& checker, const Trajectory& trajectory,
                        const std::vector<Eigen::MatrixXd>& covariances,
                        const RiskSettings& settings, bool segments, const std::string& caller,
                        const Context& context) {
  const auto start = Clock::now();
  const int dof = checker.robot().dof();
  ValidateSettings(settings, dof, caller);
  ValidateTrajectory(trajectory, covariances, dof, segments, caller);
  ValidateThreads(context, caller);
  RiskIntegral integral(checker, trajectory, covariances, settings, segments, caller, context);
  if (settings.shortcut) integral.PlaceClearanceCenters();
  integral.CheckWaypointNodes();
  integral.CheckSegmentNodes();
  TrajectoryRisk risk = integral.Sums();
  risk.seconds = Since(start);
  return risk;
}

}  // namespace

double WaypointRisk(const CollisionChecker& checker, const Eigen::VectorXd& mean,
                    const Eigen::MatrixXd& covariance, const RiskSettings& settings,
                    const Context& context) {
  const int dof = checker.robot().dof();
  if (mean.size() != dof || !mean.allFinite()) {
    throw Error(fmt::format("WaypointRisk: mean must be {} finite joint positions, got size {}",
                            dof, mean.size()));
  }
  Trajectory one;
  one.q = {mean};
  return Estimate(checker, one, {covariance}, settings, false, "WaypointRisk", context).total;
}

TrajectoryRisk EstimateTrajectoryRisk(const CollisionChecker& checker,
                                      const Trajectory& trajectory,
                                      const std::vector<Eigen::MatrixXd>& covariances,
                                      const RiskSettings& settings, const Context& context) {
  TrajectoryRisk risk =
      Estimate(checker, trajectory, covariances, settings, settings.mode == RiskMode::kContinuous,
               "EstimateTrajectoryRisk", context);
  spdlog::debug(
      "risk: {} waypoints, {} {} mode, total {:.4g}, {} collision checks ({} skipped by the "
      "clearance bound), {} distance queries, {:.3f} s",
      trajectory.size(), ToString(settings.estimator), ToString(settings.mode), risk.total,
      risk.collision_checks, risk.skipped_checks, risk.distance_queries, risk.seconds);
  return risk;
}

namespace {

// the lqg belongs to the trajectory
void ValidateMotion(const CollisionChecker& checker, const Trajectory& trajectory,
                    const LqgResult& lqg, const std::string& caller) {
  const int dof = checker.robot().dof(), J = lqg.control_steps();
  if (lqg.size() != trajectory.size() || lqg.B.cols() != dof || lqg.dt != trajectory.dt ||
      static_cast<int>(lqg.F.size()) != J || static_cast<int>(lqg.L.size()) != J - 1 ||
      lqg.noise_factor.size() == 0) {
    throw Error(fmt::format(
        "{}: the LQG-MP result ({} waypoints, {} joints, dt {:g}) is not ComputeLqgMp's for this "
        "trajectory ({} waypoints, {} joints, dt {:g}); compute it on the same trajectory",
        caller, lqg.size(), lqg.B.cols(), lqg.dt, trajectory.size(), dof, trajectory.dt));
  }
}

}  // namespace

// the settings ask for an interval the samples can give
void ValidateMotionRiskSettings(const MotionRiskSettings& s, const std::string& caller) {
  RiskSettings walk;
  walk.edge_resolution = s.edge_resolution;
  ValidateSettings(walk, 1, caller);
  if (s.estimator == RiskEstimator::kGaussHermite) {
    throw Error(caller + ": settings.estimator must be mc or qmc, got gh");
  }
  if (!(s.confidence > 0 && s.confidence < 1)) {
    throw Error(
        fmt::format("{}: settings.confidence {:g} must be in (0, 1)", caller, s.confidence));
  }
  // fewest samples whose zero count bounds the risk below 1/2
  const double needed = std::ceil(std::log(0.5 * (1 - s.confidence)) / std::log(0.5));
  if (s.samples < needed || s.samples > kMaxPoints) {
    throw Error(fmt::format("{}: settings.samples = {} must be in {}..{} for a {:g}% interval",
                            caller, s.samples, needed, kMaxPoints, 100 * s.confidence));
  }
  if (s.estimator == RiskEstimator::kQuasiMonteCarlo &&
      (s.replicates < 2 || s.samples % s.replicates != 0)) {
    throw Error(
        fmt::format("{}: settings.replicates = {} must be >= 2 and divide settings.samples = {}",
                    caller, s.replicates, s.samples));
  }
}

namespace {

// standard normal inputs (dim x samples): independent draws, or `replicates` digital shifts of
// the same Sobol points (the inputs past kMaxSobolInputs drawn at random with each shift)
Eigen::MatrixXd MotionInputs(int dim, const MotionRiskSettings& s) {
  if (s.estimator == RiskEstimator::kMonteCarlo) return RandomNormalPoints(dim, s.samples, s.seed);
  const int per = s.samples / s.replicates, sobol = std::min(dim, kMaxSobolInputs);
  Eigen::MatrixXd z(dim, s.samples);
  std::mt19937_64 rng(s.seed);
  for (int r = 0; r < s.replicates; ++r) {
    const std::uint64_t shift = rng(), rest = rng();
    z.block(0, r * per, sobol, per) = SobolNormalPoints(sobol, per, shift);
    if (dim > sobol) {
      z.block(sobol, r * per, dim - sobol, per) = RandomNormalPoints(dim - sobol, per, rest);
    }
  }
  return z;
}

// the estimate and its interval from which samples collide
void SetInterval(const std::vector<char>& hit, const MotionRiskSettings& s, MotionRisk& risk) {
  risk.samples = static_cast<int>(hit.size());
  risk.confidence = s.confidence;
  risk.collisions = static_cast<int>(std::count(hit.begin(), hit.end(), 1));
  risk.estimate = static_cast<double>(risk.collisions) / risk.samples;
  std::tie(risk.lower, risk.upper) = BinomialInterval(risk.collisions, risk.samples, s.confidence);
  if (s.estimator != RiskEstimator::kQuasiMonteCarlo) return;
  const int R = s.replicates, per = risk.samples / R;
  std::vector<double> mean(R, 0.0);
  for (int i = 0; i < risk.samples; ++i) mean[i / per] += hit[i] ? 1.0 / per : 0.0;
  double square = 0;
  for (double m : mean) square += (m - risk.estimate) * (m - risk.estimate);
  // replicates that all agree give no spread: keep the pooled count's interval
  if (!(square > 1e-300)) return;
  const double half =
      StudentTQuantile(0.5 + 0.5 * s.confidence, R - 1) * std::sqrt(square / (R - 1) / R);
  risk.lower = std::max(0.0, risk.estimate - half);
  risk.upper = std::min(1.0, risk.estimate + half);
}

}  // namespace

MotionRisk EstimateMotionRisk(const CollisionChecker& checker, const Trajectory& trajectory,
                              const LqgResult& lqg, const MotionRiskSettings& settings,
                              const Context& context) {
  const auto start = Clock::now();
  const std::string caller = "EstimateMotionRisk";
  const int dof = checker.robot().dof();
  // the segment walk's settings: one point per waypoint (unused), the motion's resolution
  RiskSettings walk;
  walk.estimator = RiskEstimator::kMonteCarlo;
  walk.samples = 1;
  walk.edge_resolution = settings.edge_resolution;
  walk.shortcut = settings.shortcut;
  ValidateMotionRiskSettings(settings, caller);
  ValidateSettings(walk, dof, caller);
  ValidateMotion(checker, trajectory, lqg, caller);
  const std::vector<Eigen::MatrixXd> covariances = lqg.PositionCovariances();
  ValidateTrajectory(trajectory, covariances, dof, true, caller);
  ValidateThreads(context, caller);
  RiskIntegral integral(checker, trajectory, covariances, walk, true, caller, context);
  if (settings.shortcut) integral.PlaceClearanceCenters(true);
  const std::vector<char> hit =
      integral.CheckMotionSamples(
          lqg, MotionInputs(checker.obstacle_inputs() + lqg.InputSize(), settings));
  MotionRisk risk;
  SetInterval(hit, settings, risk);
  const Tally total = integral.Total();
  risk.collision_checks = total.checks;
  risk.distance_queries = total.queries;
  risk.query_seconds = total.query_seconds();
  risk.seconds = Since(start);
  spdlog::debug(
      "motion risk: {} waypoints, {} {} samples, {} collide: {:.4g} in [{:.4g}, {:.4g}], {} "
      "collision checks, {} distance queries, {:.3f} s",
      trajectory.size(), risk.samples, ToString(settings.estimator), risk.collisions, risk.estimate,
      risk.lower, risk.upper, risk.collision_checks, risk.distance_queries, risk.seconds);
  return risk;
}

}  // namespace pchekov
