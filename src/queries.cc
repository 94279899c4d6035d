#include "pchekov/queries.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <random>

#include "custom_entries.h"
#include "json_reader.h"
#include "pchekov/error.h"
#include "pchekov/ik.h"

namespace pchekov {
namespace {

// rotation that turns unit vector `from` onto unit vector `to` (identity when they are equal)
Eigen::Matrix3d RotationBetween(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  if (from == to) return Eigen::Matrix3d::Identity();
  return Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix();
}

// a target pose of the end-effector site at p whose approach axis (`axis`, site frame) lies
// within max_tilt of `direction` (world), uniform over that cap, with a random turn about it
Eigen::Isometry3d RandomApproachPose(const Eigen::Vector3d& p, const Eigen::Vector3d& axis,
                                     const Eigen::Vector3d& direction, double max_tilt,
                                     std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  // uniform over the spherical cap around -z, then turned onto the direction
  const double cos_tilt = 1 - u(rng) * (1 - std::cos(max_tilt));
  const double azimuth = 2 * M_PI * u(rng);
  const double sin_tilt = std::sqrt(std::max(0.0, 1 - cos_tilt * cos_tilt));
  Eigen::Vector3d z(sin_tilt * std::cos(azimuth), sin_tilt * std::sin(azimuth), -cos_tilt);
  const Eigen::Vector3d down(0, 0, -1);
  if (direction != down) z = RotationBetween(down, direction) * z;
  const Eigen::Vector3d ref = std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x0 = (ref - ref.dot(z) * z).normalized();
  const Eigen::Vector3d y0 = z.cross(x0);
  const double yaw = 2 * M_PI * u(rng);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = std::cos(yaw) * x0 + std::sin(yaw) * y0;
  X.linear().col(1) = z.cross(X.linear().col(0));
  X.linear().col(2) = z;
  // the frame's z axis is the approach axis; turn the site so that its own axis lands there
  if (axis != Eigen::Vector3d::UnitZ()) {
    X.linear() = X.linear() * RotationBetween(axis, Eigen::Vector3d::UnitZ());
  }
  X.translation() = p;
  return X;
}

class Sampler {
 public:
  Sampler(const CollisionChecker& checker, const QueryRegions& regions,
          const QuerySettings& settings, unsigned seed)
      : checker_(checker), robot_(checker.robot()), regions_(regions), settings_(settings),
        rng_(seed), data_(robot_.MakeData()) {}

  // a collision-free configuration whose end effector lies in `box`, or throws
  // (`region` names the box in errors)
  Eigen::VectorXd Configuration(const Box3& box, const std::string& region, bool near_limit,
                                const std::string& what) {
    std::uniform_real_distribution<double> u(0, 1);
    const int n = robot_.dof();
    const Eigen::VectorXd& lo = robot_.lower_limits();
    const Eigen::VectorXd& hi = robot_.upper_limits();
    for (int pose = 0; pose < settings_.max_poses; ++pose) {
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) p[k] = box.lo[k] + u(rng_) * (box.hi[k] - box.lo[k]);
      const Eigen::Isometry3d X_WT = RandomApproachPose(
          p, robot_.approach_axis(), regions_.approach_direction, regions_.max_tilt, rng_);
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
    throw Error(fmt::format(
        "SampleQueries: scene '{}': no collision-free {} found in {} sampled poses in {}; check "
        "that the arm reaches it with its approach axis within max_tilt of approach_direction",
        robot_.scene_path(), what, settings_.max_poses, region));
  }

  Eigen::Vector3d EndEffector(const Eigen::VectorXd& q) {
    return robot_.EndEffectorPose(data_.get(), q).translation();
  }
  double Uniform() { return std::uniform_real_distribution<double>(0, 1)(rng_); }

 private:
  const CollisionChecker& checker_;
  const Robot& robot_;
  QueryRegions regions_;
  QuerySettings settings_;
  std::mt19937_64 rng_;
  DataPtr data_;
};



std::string Entry(const char* field) { return std::string("pchekov:queries:") + field; }

// a declared region: 6 values, lo <= hi in each coordinate
std::optional<Box3> DeclaredBox(const mjModel* m, const std::string& where, const char* field) {
  const auto v = internal::CustomNumeric(m, Entry(field));
  if (!v) return std::nullopt;
  if (v->size() != 6 || !Eigen::Map<const Eigen::VectorXd>(v->data(), 6).allFinite()) {
    throw Error(where + ", " + Entry(field) + ": give 6 finite values, xmin ymin zmin xmax ymax "
                "zmax (world frame, m)");
  }
  Box3 box{Eigen::Vector3d(v->data()), Eigen::Vector3d(v->data() + 3)};
  if (!(box.lo.array() <= box.hi.array()).all()) {
    throw Error(where + ", " + Entry(field) + ": the box is empty (a min above its max)");
  }
  return box;
}

// how errors name a region: its entry, or the reach box when the scene declares none
std::string RegionName(const QueryRegions& regions, const char* field) {
  return regions.declared ? Entry(field) : "the arm's reach box";
}

// the arm's reach: a box around its first joint as wide as the chain from there to the site
QueryRegions ReachRegions(const Robot& robot) {
  const mjModel* m = robot.model();
  DataPtr d = robot.MakeData();
  mj_kinematics(m, d.get());
  int joint = -1;
  for (int j = 0; j < m->njnt; ++j) {
    if (m->jnt_qposadr[j] == robot.qpos_address()[0]) joint = j;
  }
  const int first_body = m->jnt_bodyid[joint];
  const int site = robot.end_effector_site();
  double reach = Eigen::Map<const Eigen::Vector3d>(m->site_pos + 3 * site).norm();
  for (int b = m->site_bodyid[site]; b != first_body && b > 0; b = m->body_parentid[b]) {
    reach += Eigen::Map<const Eigen::Vector3d>(m->body_pos + 3 * b).norm();
  }
  const Eigen::Vector3d centre = Eigen::Map<const Eigen::Vector3d>(d->xanchor + 3 * joint);
  QueryRegions regions;
  regions.start = regions.goal = {centre.array() - reach, centre.array() + reach};
  return regions;
}

}  // namespace

QueryRegions SceneQueryRegions(const Robot& robot) {
  const mjModel* m = robot.model();
  const std::string where = "scene '" + robot.scene_path() + "'";
  const auto start = DeclaredBox(m, where, "start_region");
  const auto goal = DeclaredBox(m, where, "goal_region");
  if (!start && !goal) {
    QueryRegions regions = ReachRegions(robot);
    spdlog::warn("{} declares no query regions (pchekov:queries:start_region, goal_region): "
                 "sampling start and goal anywhere within the arm's reach, in any orientation",
                 where);
    return regions;
  }
  if (!start || !goal) {
    throw Error(where + ": declares " + Entry(start ? "start_region" : "goal_region") +
                " but not " + Entry(start ? "goal_region" : "start_region") + "; give both");
  }
  QueryRegions regions;
  regions.declared = true;
  regions.start = *start;
  regions.goal = *goal;
  regions.start_exclusion = DeclaredBox(m, where, "start_exclusion");
  if (const auto v = internal::CustomNumeric(m, Entry("approach_direction"))) {
    const bool ok = v->size() == 3 && Eigen::Map<const Eigen::Vector3d>(v->data()).allFinite();
    if (!ok || !(Eigen::Map<const Eigen::Vector3d>(v->data()).norm() > 1e-9)) {
      throw Error(where + ", " + Entry("approach_direction") +
                  ": give 3 finite values, not all 0 (a world-frame direction)");
    }
    regions.approach_direction = Eigen::Vector3d(v->data()).normalized();
  }
  if (const auto v = internal::CustomNumeric(m, Entry("max_tilt"))) {
    if (v->size() != 1 || !((*v)[0] >= 0 && (*v)[0] <= M_PI)) {
      throw Error(where + ", " + Entry("max_tilt") + ": give one angle in [0, pi] (rad)");
    }
    regions.max_tilt = (*v)[0];
  }
  if (const auto text = internal::CustomText(m, Entry("either_way"))) {
    if (*text != "true" && *text != "false") {
      throw Error(where + ", " + Entry("either_way") + ": write \"true\" or \"false\", not \"" +
                  *text + "\"");
    }
    regions.either_way = *text == "true";
  }
  return regions;
}

std::vector<Query> SampleQueries(const CollisionChecker& checker, int count, unsigned seed,
                                 const QuerySettings& settings) {
  if (count < 0) throw Error(fmt::format("SampleQueries: count must be >= 0, got {}", count));
  const QueryRegions regions = SceneQueryRegions(checker.robot());
  Sampler sampler(checker, regions, settings, seed);
  std::vector<Query> queries;
  for (int k = 0; k < count; ++k) {
    Query query;
    query.near_limit = sampler.Uniform() < settings.near_limit_share;
    const bool limit_at_start = sampler.Uniform() < 0.5;
    const bool swap = regions.either_way && sampler.Uniform() < 0.5;
    const Box3& a = swap ? regions.goal : regions.start;
    const Box3& b = swap ? regions.start : regions.goal;
    const std::string a_name = RegionName(regions, swap ? "goal_region" : "start_region");
    const std::string b_name = RegionName(regions, swap ? "start_region" : "goal_region");
    do {
      query.start = sampler.Configuration(a, a_name, query.near_limit && limit_at_start, "start");
      query.start_ee = sampler.EndEffector(query.start);
    } while (regions.start_exclusion && regions.start_exclusion->Contains(query.start_ee));
    query.goal = sampler.Configuration(b, b_name, query.near_limit && !limit_at_start, "goal");
    query.goal_ee = sampler.EndEffector(query.goal);
    queries.push_back(std::move(query));
  }
  spdlog::info("sampled {} queries (seed {})", count, seed);
  return queries;
}

std::string QueriesToJson(const std::vector<Query>& queries) {
  internal::Json out = internal::Json::array();
  for (const Query& q : queries) {
    internal::Json entry = {{"start", internal::ToStdVector(q.start)},
                            {"goal", internal::ToStdVector(q.goal)}};
    // end-effector positions are optional on input (NaN when absent): written only when known,
    // so that the file reads back
    if (q.start_ee.allFinite()) entry["start_ee"] = internal::ToStdVector(q.start_ee);
    if (q.goal_ee.allFinite()) entry["goal_ee"] = internal::ToStdVector(q.goal_ee);
    entry["near_limit"] = q.near_limit;
    out.push_back(std::move(entry));
  }
  return out.dump(1) + "\n";
}

std::vector<Query> QueriesFromJson(const std::string& text, const Robot& robot,
                                   const std::string& source) {
  const internal::Json in = internal::ParseJson(text, source);
  if (!in.is_array()) throw Error(source + ": expected a JSON array of queries");
  std::vector<Query> queries;
  for (size_t k = 0; k < in.size(); ++k) {
    const std::string where = fmt::format("{}: query {}", source, k);
    if (!in[k].is_object()) throw Error(where + " is not an object");
    const internal::JsonReader r(where);
    Query q;
    q.start = r.Vector(in[k], "start");
    q.goal = r.Vector(in[k], "goal");
    robot.CheckConfiguration(q.start, where + " start");
    robot.CheckConfiguration(q.goal, where + " goal");
    q.start_ee.setConstant(NAN);
    q.goal_ee.setConstant(NAN);
    if (in[k].contains("start_ee")) q.start_ee = r.Vector(in[k], "start_ee", 3);
    if (in[k].contains("goal_ee")) q.goal_ee = r.Vector(in[k], "goal_ee", 3);
    if (in[k].contains("near_limit")) q.near_limit = r.Bool(in[k], "near_limit");
    queries.push_back(std::move(q));
  }
  return queries;
}

}  // namespace pchekov
