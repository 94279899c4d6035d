#include "pchekov/queries.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "pchekov/error.h"
#include "pchekov/ik.h"

namespace pchekov {
namespace {

struct Box {
  Eigen::Vector3d lo, hi;
  bool Contains(const Eigen::Vector3d& p) const {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
};

Eigen::Vector3d GeomPos(const mjModel* m, int g) {
  return Eigen::Map<const Eigen::Vector3d>(m->geom_pos + 3 * g);
}

// a target pose at p with the site's z axis within max_tilt of straight down, random yaw
Eigen::Isometry3d RandomDownPose(const Eigen::Vector3d& p, double max_tilt, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  // uniform over the spherical cap around -z
  const double cos_tilt = 1 - u(rng) * (1 - std::cos(max_tilt));
  const double azimuth = 2 * M_PI * u(rng);
  const double sin_tilt = std::sqrt(std::max(0.0, 1 - cos_tilt * cos_tilt));
  const Eigen::Vector3d z(sin_tilt * std::cos(azimuth), sin_tilt * std::sin(azimuth), -cos_tilt);
  const Eigen::Vector3d ref = std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x0 = (ref - ref.dot(z) * z).normalized();
  const Eigen::Vector3d y0 = z.cross(x0);
  const double yaw = 2 * M_PI * u(rng);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = std::cos(yaw) * x0 + std::sin(yaw) * y0;
  X.linear().col(1) = z.cross(X.linear().col(0));
  X.linear().col(2) = z;
  X.translation() = p;
  return X;
}

class Sampler {
 public:
  Sampler(const CollisionChecker& checker, const QuerySettings& settings, unsigned seed)
      : checker_(checker), robot_(checker.robot()), settings_(settings), rng_(seed),
        data_(robot_.MakeData()) {}

  // a collision-free configuration whose end effector lies in `box`, or throws
  Eigen::VectorXd Configuration(const Box& box, bool near_limit, const std::string& what) {
    std::uniform_real_distribution<double> u(0, 1);
    const int n = robot_.dof();
    const Eigen::VectorXd& lo = robot_.lower_limits();
    const Eigen::VectorXd& hi = robot_.upper_limits();
    for (int pose = 0; pose < settings_.max_poses; ++pose) {
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) p[k] = box.lo[k] + u(rng_) * (box.hi[k] - box.lo[k]);
      const Eigen::Isometry3d X_WT = RandomDownPose(p, settings_.max_tilt, rng_);
      std::vector<bool> frozen(n, false);
      int limit_joint = -1;
      double limit_value = 0;
      if (near_limit) {
        // one joint in the outer 10% of its range, clear of the limit itself
        limit_joint = static_cast<int>(u(rng_) * n) % n;
        const double band = 0.1 * (hi[limit_joint] - lo[limit_joint]) - settings_.limit_clearance;
        const double offset = settings_.limit_clearance + u(rng_) * band;
        limit_value = u(rng_) < 0.5 ? lo[limit_joint] + offset : hi[limit_joint] - offset;
        frozen[limit_joint] = true;
      }
      for (int s = 0; s < settings_.ik_seeds; ++s) {
        Eigen::VectorXd seed(n);
        for (int i = 0; i < n; ++i) seed[i] = lo[i] + u(rng_) * (hi[i] - lo[i]);
        if (limit_joint >= 0) seed[limit_joint] = limit_value;
        const auto q = SolveIk(robot_, data_.get(), X_WT, seed, IkSettings{}, frozen);
        if (!q) continue;
        const bool clear = ((*q - lo).array() >= settings_.limit_clearance).all() &&
                           ((hi - *q).array() >= settings_.limit_clearance).all();
        if (clear && !checker_.InCollision(data_.get(), *q)) return *q;
      }
    }
    throw Error("SampleQueries: no collision-free " + what + " found in " +
                std::to_string(settings_.max_poses) + " sampled poses");
  }

  Eigen::Vector3d EndEffector(const Eigen::VectorXd& q) {
    return robot_.EndEffectorPose(data_.get(), q).translation();
  }
  double Uniform() { return std::uniform_real_distribution<double>(0, 1)(rng_); }

 private:
  const CollisionChecker& checker_;
  const Robot& robot_;
  QuerySettings settings_;
  std::mt19937_64 rng_;
  DataPtr data_;
};

Eigen::VectorXd JsonVector(const nlohmann::json& entry, const char* field, const std::string& where) {
  if (!entry.contains(field)) throw Error(where + ": missing field '" + field + "'");
  const auto& a = entry.at(field);
  if (!a.is_array()) throw Error(where + ": field '" + field + "' is not an array");
  Eigen::VectorXd v(a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    if (!a[i].is_number()) throw Error(where + ": " + field + "[" + std::to_string(i) + "] is not a number");
    v[i] = a[i].get<double>();
  }
  return v;
}

std::vector<double> ToStd(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

}  // namespace

SceneKind DetectSceneKind(const mjModel* m) {
  if (mj_name2id(m, mjOBJ_GEOM, "pole") >= 0) return SceneKind::kPole;
  if (mj_name2id(m, mjOBJ_GEOM, "container_floor") >= 0 &&
      mj_name2id(m, mjOBJ_GEOM, "container_wall_xn") >= 0) {
    return SceneKind::kContainer;
  }
  return SceneKind::kGeneric;
}

std::vector<Query> SampleQueries(const CollisionChecker& checker, int count, unsigned seed,
                                 const QuerySettings& settings) {
  if (count < 0) throw Error("SampleQueries: count must be >= 0, got " + std::to_string(count));
  const mjModel* m = checker.robot().model();
  const Box region{settings.region_min, settings.region_max};
  Box start_box = region, goal_box = region;
  Box forbidden_start{Eigen::Vector3d::Constant(1), Eigen::Vector3d::Constant(-1)};  // empty
  const SceneKind kind = DetectSceneKind(m);
  if (kind == SceneKind::kPole) {
    const double y = GeomPos(m, mj_name2id(m, mjOBJ_GEOM, "pole")).y();
    start_box.hi.y() = y - 0.10;
    goal_box.lo.y() = y + 0.10;
  } else if (kind == SceneKind::kContainer) {
    const int floor = mj_name2id(m, mjOBJ_GEOM, "container_floor");
    const int wall = mj_name2id(m, mjOBJ_GEOM, "container_wall_xn");
    const Eigen::Vector3d c = GeomPos(m, floor);
    const Eigen::Vector3d half(m->geom_size[3 * floor], m->geom_size[3 * floor + 1],
                               m->geom_size[3 * floor + 2]);
    const double wall_thickness = 2 * m->geom_size[3 * wall];
    const double floor_top = c.z() + half.z();
    const double inset = wall_thickness + 0.06;
    goal_box.lo << c.x() - half.x() + inset, c.y() - half.y() + inset, floor_top + 0.06;
    goal_box.hi << c.x() + half.x() - inset, c.y() + half.y() - inset, floor_top + 0.12;
    // the start is over the table but not above the container's footprint
    forbidden_start.lo << c.x() - half.x() - 0.05, c.y() - half.y() - 0.05, -1e9;
    forbidden_start.hi << c.x() + half.x() + 0.05, c.y() + half.y() + 0.05, 1e9;
  }

  Sampler sampler(checker, settings, seed);
  std::vector<Query> queries;
  for (int k = 0; k < count; ++k) {
    Query query;
    query.near_limit = sampler.Uniform() < settings.near_limit_share;
    const bool limit_at_start = sampler.Uniform() < 0.5;
    // pole scene: either side may be the start
    const bool swap = kind == SceneKind::kPole && sampler.Uniform() < 0.5;
    const Box& a = swap ? goal_box : start_box;
    const Box& b = swap ? start_box : goal_box;
    do {
      query.start = sampler.Configuration(a, query.near_limit && limit_at_start, "start");
      query.start_ee = sampler.EndEffector(query.start);
    } while (forbidden_start.Contains(query.start_ee));
    query.goal = sampler.Configuration(b, query.near_limit && !limit_at_start, "goal");
    query.goal_ee = sampler.EndEffector(query.goal);
    queries.push_back(std::move(query));
  }
  spdlog::info("sampled {} queries (seed {})", count, seed);
  return queries;
}

std::string QueriesToJson(const std::vector<Query>& queries) {
  nlohmann::json out = nlohmann::json::array();
  for (const Query& q : queries) {
    nlohmann::json entry = {{"start", ToStd(q.start)}, {"goal", ToStd(q.goal)}};
    // end-effector positions are optional on input (NaN when absent): written only when known,
    // so that the file reads back
    if (q.start_ee.allFinite()) entry["start_ee"] = ToStd(q.start_ee);
    if (q.goal_ee.allFinite()) entry["goal_ee"] = ToStd(q.goal_ee);
    entry["near_limit"] = q.near_limit;
    out.push_back(std::move(entry));
  }
  return out.dump(1) + "\n";
}

std::vector<Query> QueriesFromJson(const std::string& text, const Robot& robot,
                                   const std::string& source) {
  nlohmann::json in;
  try {
    in = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(source + ": not valid JSON (" + e.what() + ")");
  }
  if (!in.is_array()) throw Error(source + ": expected a JSON array of queries");
  std::vector<Query> queries;
  for (size_t k = 0; k < in.size(); ++k) {
    const std::string where = source + ": query " + std::to_string(k);
    if (!in[k].is_object()) throw Error(where + " is not an object");
    Query q;
    q.start = JsonVector(in[k], "start", where);
    q.goal = JsonVector(in[k], "goal", where);
    robot.CheckConfiguration(q.start, where + " start");
    robot.CheckConfiguration(q.goal, where + " goal");
    q.start_ee.setConstant(NAN);
    q.goal_ee.setConstant(NAN);
    for (const char* field : {"start_ee", "goal_ee"}) {
      if (!in[k].contains(field)) continue;
      const Eigen::VectorXd p = JsonVector(in[k], field, where);
      if (p.size() != 3) throw Error(where + ": field '" + field + "' needs 3 values");
      (std::string(field) == "start_ee" ? q.start_ee : q.goal_ee) = p;
    }
    if (in[k].contains("near_limit")) {
      if (!in[k]["near_limit"].is_boolean()) {
        throw Error(where + ": field 'near_limit' is not a boolean");
      }
      q.near_limit = in[k]["near_limit"].get<bool>();
    }
    queries.push_back(std::move(q));
  }
  return queries;
}

}  // namespace pchekov
