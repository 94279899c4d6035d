#include "pchekov/collision.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>

#include "pchekov/error.h"

namespace pchekov {

// a free list of mjData for one model; Borrow() hands one out for the duration of a call
class CollisionChecker::DataPool {
 public:
  DataPool(const mjModel* m, const Eigen::VectorXd& qpos) : model_(m), qpos_(qpos) {}

  DataLease Borrow() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!free_.empty()) {
        DataPtr d = std::move(free_.back());
        free_.pop_back();
        return DataLease(this, std::move(d));
      }
    }
    DataPtr d(mj_makeData(model_), mj_deleteData);
    if (!d) throw Error("CollisionChecker: mj_makeData failed");
    mju_copy(d->qpos, qpos_.data(), model_->nq);
    return DataLease(this, std::move(d));
  }

 private:
  friend class DataLease;
  void Return(DataPtr d) {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(d));
  }

  const mjModel* model_;
  Eigen::VectorXd qpos_;
  std::mutex mutex_;
  std::vector<DataPtr> free_;
};

CollisionChecker::DataLease::DataLease(DataPool* pool, DataPtr d) : pool_(pool), d_(std::move(d)) {}

CollisionChecker::DataLease::~DataLease() {
  if (d_) pool_->Return(std::move(d_));
}

CollisionChecker::DataLease CollisionChecker::BorrowData() const { return pool_->Borrow(); }

namespace {

bool Collides(const mjModel* m, int g) { return m->geom_contype[g] || m->geom_conaffinity[g]; }

// farthest distance from point a (body frame of b) to any collision geom in b's subtree,
// valid for every configuration of the joints below b
double SubtreeReach(const mjModel* m, int b, const Eigen::Vector3d& a) {
  double reach = 0;
  for (int g = m->body_geomadr[b]; g >= 0 && g < m->body_geomadr[b] + m->body_geomnum[b]; ++g) {
    if (!Collides(m, g)) continue;
    const Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(m->geom_pos + 3 * g);
    reach = std::max(reach, (p - a).norm() + m->geom_rbound[g]);
  }
  for (int c = b + 1; c < m->nbody; ++c) {
    if (m->body_parentid[c] != b) continue;
    // the child's frame turns about its joint anchor, which is fixed in b's frame
    Eigen::Vector3d anchor_c = Eigen::Vector3d::Zero();
    if (m->body_jntnum[c] > 0) {
      anchor_c = Eigen::Map<const Eigen::Vector3d>(m->jnt_pos + 3 * m->body_jntadr[c]);
    }
    const Eigen::Vector3d pos = Eigen::Map<const Eigen::Vector3d>(m->body_pos + 3 * c);
    const mjtNum* q = m->body_quat + 4 * c;
    const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
    const Eigen::Vector3d anchor_in_b = pos + quat * anchor_c;
    reach = std::max(reach, (anchor_in_b - a).norm() + SubtreeReach(m, c, anchor_c));
  }
  return reach;
}

// lower bound on the distance (m) from geom g to box geom `box` at d's poses: g is inside the
// set of points within r of a segment (a capsule's axis, or g's centre with r its bounding
// radius), and the segment's bounding box in the box's frame is at least as far from the box
// as the segment is
double BoxDistanceLowerBound(const mjModel* m, const mjData* d, int g, int box) {
  const bool capsule = m->geom_type[g] == mjGEOM_CAPSULE;
  const double half_length = capsule ? m->geom_size[3 * g + 1] : 0;
  const double radius = capsule ? m->geom_size[3 * g] : m->geom_rbound[g];
  const mjtNum* gmat = d->geom_xmat + 9 * g;
  const mjtNum axis_world[3] = {gmat[2], gmat[5], gmat[8]};  // g's local z: a capsule's axis
  const mjtNum* bmat = d->geom_xmat + 9 * box;
  const mjtNum* half = m->geom_size + 3 * box;
  mjtNum offset[3], centre[3], axis[3];  // centre and axis in the box's frame
  mju_sub3(offset, d->geom_xpos + 3 * g, d->geom_xpos + 3 * box);
  mju_rotVecMatT(centre, offset, bmat);
  mju_rotVecMatT(axis, axis_world, bmat);
  double gap2 = 0;
  for (int j = 0; j < 3; ++j) {
    const double gap = std::abs(centre[j]) - half_length * std::abs(axis[j]) - half[j];
    if (gap > 0) gap2 += gap * gap;
  }
  return std::sqrt(gap2) - radius;
}

bool Excluded(const mjModel* m, int b1, int b2) {
  if (b1 > b2) std::swap(b1, b2);
  const int signature = ((b1 + 1) << 16) + b2 + 1;
  return std::find(m->exclude_signature, m->exclude_signature + m->nexclude, signature) !=
         m->exclude_signature + m->nexclude;
}

// true when mj_collision's filters let geoms g1 and g2 collide: contype/conaffinity, not on one
// welded body, not welded parent and child (unless the model disables that filter), no
// <exclude> of their bodies
bool MayCollide(const mjModel* m, int g1, int g2) {
  if (!(m->geom_contype[g1] & m->geom_conaffinity[g2]) &&
      !(m->geom_contype[g2] & m->geom_conaffinity[g1])) {
    return false;
  }
  const int b1 = m->geom_bodyid[g1], b2 = m->geom_bodyid[g2];
  const int weld1 = m->body_weldid[b1], weld2 = m->body_weldid[b2];
  if (weld1 == weld2) return false;
  const int parent1 = m->body_weldid[m->body_parentid[weld1]];
  const int parent2 = m->body_weldid[m->body_parentid[weld2]];
  const bool filter_parent = !(m->opt.disableflags & mjDSBL_FILTERPARENT);
  if (filter_parent && weld1 != 0 && weld2 != 0 && (weld1 == parent2 || weld2 == parent1)) {
    return false;
  }
  return !Excluded(m, b1, b2);
}

}  // namespace

// the poses mj_kinematics gives at home, and what ArmKinematics recomputes
struct CollisionChecker::HomePoses {
  std::vector<int> other_qpos;            // qpos indices of every joint outside the arm's
  std::vector<mjtNum> qpos;               // (nq) home
  std::vector<mjtNum> xpos, xquat, xmat;  // (nbody x 3, 4, 9)
  std::vector<int> arm_bodies;            // bodies the arm's joints move, parents first
  std::vector<int> arm_body_geoms, other_geoms;
  std::vector<mjtNum> geom_xpos, geom_xmat;  // (ngeom x 3, 9)

  // null when a body the arm moves has a joint other than a hinge or slide, or is a mocap body
  static std::unique_ptr<HomePoses> Make(const Robot& robot) {
    const mjModel* m = robot.model();
    auto h = std::make_unique<HomePoses>();
    for (int b = 1; b < m->nbody; ++b) {
      if (!robot.IsArmBody(b)) continue;
      if (m->body_mocapid[b] >= 0) return nullptr;
      for (int j = m->body_jntadr[b]; j >= 0 && j < m->body_jntadr[b] + m->body_jntnum[b]; ++j) {
        if (m->jnt_type[j] != mjJNT_HINGE && m->jnt_type[j] != mjJNT_SLIDE) return nullptr;
      }
      h->arm_bodies.push_back(b);  // mujoco numbers every body after its parent
    }
    std::vector<bool> arm_qpos(m->nq, false);
    for (int a : robot.qpos_address()) arm_qpos[a] = true;
    for (int a = 0; a < m->nq; ++a) {
      if (!arm_qpos[a]) h->other_qpos.push_back(a);
    }
    for (int g = 0; g < m->ngeom; ++g) {
      (robot.IsArmBody(m->geom_bodyid[g]) ? h->arm_body_geoms : h->other_geoms).push_back(g);
    }
    DataPtr d = robot.MakeData();
    mj_kinematics(m, d.get());
    h->qpos.assign(d->qpos, d->qpos + m->nq);
    h->xpos.assign(d->xpos, d->xpos + 3 * m->nbody);
    h->xquat.assign(d->xquat, d->xquat + 4 * m->nbody);
    h->xmat.assign(d->xmat, d->xmat + 9 * m->nbody);
    h->geom_xpos.assign(d->geom_xpos, d->geom_xpos + 3 * m->ngeom);
    h->geom_xmat.assign(d->geom_xmat, d->geom_xmat + 9 * m->ngeom);
    return h;
  }
};

// every pair with an arm geom that mj_collision would test (explicit <pair>s are refused at
// construction, so the filters above are the whole story)
std::vector<CollisionChecker::GeomPair> CollisionChecker::ArmPairs(
    const mjModel* m, const std::vector<bool>& arm_geom) {
  if (m->npair > 0) {
    throw Error(fmt::format(
        "CollisionChecker: the model defines {} explicit <pair> contacts, which c(q) does not "
        "support",
        m->npair));
  }
  std::vector<GeomPair> pairs;
  for (int a = 0; a < m->ngeom; ++a) {
    if (!arm_geom[a]) continue;
    for (int b = 0; b < m->ngeom; ++b) {
      if (b == a || (arm_geom[b] && b < a) || !MayCollide(m, a, b)) continue;
      GeomPair p;
      p.g1 = m->geom_type[a] <= m->geom_type[b] ? a : b;
      p.g2 = p.g1 == a ? b : a;
      p.collide = mjCOLLISIONFUNC[m->geom_type[p.g1]][m->geom_type[p.g2]];
      if (!p.collide) continue;
      p.both_arm = arm_geom[b];
      // mj_collideGeoms' margin, with the override of <option><flag override>
      p.margin = (m->opt.enableflags & mjENBL_OVERRIDE)
                     ? m->opt.o_margin
                     : std::max(m->geom_margin[a], m->geom_margin[b]);
      pairs.push_back(p);
    }
  }
  return pairs;
}

namespace {

// most joints of a geom whose FreeStep terms come from the arm's leading joints
constexpr int kPrefixCapacity = 32;

// the geom of `geoms` (all on one body) about which a sphere holds them all, the smallest such
// sphere's radius (infinite with a plane, which has no bounding sphere)
std::pair<int, double> BodySphere(const mjModel* m, const std::vector<int>& geoms) {
  std::pair<int, double> best(geoms.front(), std::numeric_limits<double>::infinity());
  for (int c : geoms) {
    const Eigen::Vector3d centre = Eigen::Map<const Eigen::Vector3d>(m->geom_pos + 3 * c);
    double radius = 0;
    for (int g : geoms) {
      const Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(m->geom_pos + 3 * g);
      radius = m->geom_rbound[g] > 0 ? std::max(radius, (p - centre).norm() + m->geom_rbound[g])
                                     : std::numeric_limits<double>::infinity();
    }
    if (radius < best.second) best = {c, radius};
  }
  return best;
}

// FreeStep's terms of joint pairs, 1/2 sum_i |x_i| sum_{j > i} R_j |x_j| for x the offset and
// the direction (B00, B11), and their cross term (B01)
struct PairTerms {
  double B00, B01, B11;
};

// PairTerms summed joint by joint from the base: each joint j adds R_j |x_j| times the sum of
// |x_i| over the joints before it
struct PairSum {
  PairTerms terms{0, 0, 0};
  double before0 = 0, before1 = 0;  // sum of |x_i| over the joints added

  void Add(double a, double b, double radius) {  // a = |offset_j|, b = |direction_j|
    terms.B00 += 0.5 * radius * a * before0;
    terms.B01 += 0.5 * radius * (a * before1 + b * before0);
    terms.B11 += 0.5 * radius * b * before1;
    before0 += a;
    before1 += b;
  }
};

// the terms over `joints` (ascending: base to tip)
PairTerms PairTermsOf(const std::vector<int>& joints, const Eigen::VectorXd& offset,
                      const Eigen::VectorXd& direction, const Eigen::VectorXd& radii) {
  PairSum sum;
  for (int j : joints) sum.Add(std::abs(offset[j]), std::abs(direction[j]), radii[j]);
  return sum.terms;
}

// FreeStep's scratch for the geoms moved by the first L arm joints: |offset| and |direction|
// of those joints, and pair[L] = PairTermsOf(joints 0..L-1), every L in one pass (no
// initializers: it lives on the stack of every call)
struct LeadingJoints {
  std::array<double, kPrefixCapacity> a, b;
  std::array<PairTerms, kPrefixCapacity + 1> pair;

  void Fill(const Eigen::VectorXd& offset, const Eigen::VectorXd& direction,
            const Eigen::VectorXd& radii, int count) {
    PairSum sum;
    pair[0] = sum.terms;
    for (int j = 0; j < count; ++j) {
      a[j] = std::abs(offset[j]);
      b[j] = std::abs(direction[j]);
      sum.Add(a[j], b[j], radii[j]);
      pair[j + 1] = sum.terms;
    }
  }
};

}  // namespace

std::vector<CollisionChecker::PairGroup> CollisionChecker::GroupPairs(
    const mjModel* m, std::vector<GeomPair>& pairs) {
  auto bodies = [m](const GeomPair& p) {
    const int b1 = m->geom_bodyid[p.g1], b2 = m->geom_bodyid[p.g2];
    return std::make_pair(std::min(b1, b2), std::max(b1, b2));
  };
  std::stable_sort(pairs.begin(), pairs.end(),
                   [&](const GeomPair& a, const GeomPair& b) { return bodies(a) < bodies(b); });
  std::vector<PairGroup> groups;
  for (int begin = 0, end = 0; begin < static_cast<int>(pairs.size()); begin = end) {
    const auto key = bodies(pairs[begin]);
    std::vector<int> side1, side2;  // the group's geoms on each body
    PairGroup group;
    for (end = begin; end < static_cast<int>(pairs.size()) && bodies(pairs[end]) == key; ++end) {
      for (int g : {pairs[end].g1, pairs[end].g2}) {
        std::vector<int>& side = m->geom_bodyid[g] == key.first ? side1 : side2;
        if (std::find(side.begin(), side.end(), g) == side.end()) side.push_back(g);
      }
      group.margin = std::max(group.margin, pairs[end].margin);
    }
    const auto [center1, radius1] = BodySphere(m, side1);
    const auto [center2, radius2] = BodySphere(m, side2);
    group.center1 = center1;
    group.center2 = center2;
    group.reach = radius1 + radius2;
    group.both_arm = pairs[begin].both_arm;
    group.begin = begin;
    group.end = end;
    groups.push_back(group);
  }
  return groups;
}

template <typename MarginOf, typename Visit>
bool CollisionChecker::VisitNearPairs(const mjData* d, MarginOf margin_of, Visit visit) const {
  for (const PairGroup& group : groups_) {
    const double margin = margin_of(group);
    if (std::isfinite(group.reach)) {
      const double reach = group.reach + margin;
      const mjtNum* p1 = d->geom_xpos + 3 * group.center1;
      const mjtNum* p2 = d->geom_xpos + 3 * group.center2;
      const double dx = p1[0] - p2[0], dy = p1[1] - p2[1], dz = p1[2] - p2[2];
      if (dx * dx + dy * dy + dz * dz > reach * reach) continue;
    }
    for (int i = group.begin; i < group.end; ++i) {
      if (visit(pairs_[i], margin)) return true;
    }
  }
  return false;
}

int CollisionChecker::Collide(const mjData* d, const GeomPair& pair, double margin,
                              mjContact* con) const {
  const mjModel* m = robot_.model();
  // mj_collideGeoms' bounding-sphere test (planes have no bounding sphere)
  const double r1 = m->geom_rbound[pair.g1], r2 = m->geom_rbound[pair.g2];
  if (r1 > 0 && r2 > 0) {
    const mjtNum* p1 = d->geom_xpos + 3 * pair.g1;
    const mjtNum* p2 = d->geom_xpos + 3 * pair.g2;
    const double reach = r1 + r2 + margin;
    const double dx = p1[0] - p2[0], dy = p1[1] - p2[1], dz = p1[2] - p2[2];
    if (dx * dx + dy * dy + dz * dz > reach * reach) return 0;
    // a large box's bounding sphere (a table top's) is far looser than the box
    if (m->geom_type[pair.g2] == mjGEOM_BOX &&
        BoxDistanceLowerBound(m, d, pair.g1, pair.g2) > margin) {
      return 0;
    }
  }
  return pair.collide(m, d, con, pair.g1, pair.g2, margin);
}

CollisionChecker::CollisionChecker(const Robot& robot, CollisionSettings settings)
    : robot_(robot), settings_(settings), distance_model_(nullptr, mj_deleteModel) {
  const mjModel* m = robot.model();
  if (!(settings_.max_query_distance >= 0) || !std::isfinite(settings_.max_query_distance)) {
    throw Error(
        fmt::format("CollisionChecker: max_query_distance must be finite and >= 0, got {:g}",
                    settings_.max_query_distance));
  }
  distance_model_.reset(mj_copyModel(nullptr, m));
  for (int g = 0; g < m->ngeom; ++g) {
    // margin = gap: contacts are reported up to the margin but would never be active
    distance_model_->geom_margin[g] = settings_.max_query_distance;
    distance_model_->geom_gap[g] = settings_.max_query_distance;
  }
  pool_ = std::make_unique<DataPool>(m, robot.home_qpos());
  distance_pool_ = std::make_unique<DataPool>(distance_model_.get(), robot.home_qpos());

  arm_geom_.resize(m->ngeom);
  for (int g = 0; g < m->ngeom; ++g) arm_geom_[g] = robot.IsArmBody(m->geom_bodyid[g]);
  pairs_ = ArmPairs(m, arm_geom_);
  groups_ = GroupPairs(m, pairs_);
  arm_index_.assign(m->ngeom, -1);
  for (int g = 0; g < m->ngeom; ++g) {
    if (!arm_geom_[g] || !Collides(m, g)) continue;
    arm_index_[g] = static_cast<int>(arm_geoms_.size());
    arm_geoms_.push_back(g);
  }
  spdlog::debug("collision: {} arm geom pairs to test, in {} body pairs", pairs_.size(),
                groups_.size());

  sweep_radii_.resize(robot.dof());
  joints_.assign(robot.dof(), -1);
  for (int i = 0; i < robot.dof(); ++i) {
    int& joint = joints_[i];
    for (int j = 0; j < m->njnt; ++j) {
      if (m->jnt_qposadr[j] == robot.qpos_address()[i]) joint = j;
    }
    const Eigen::Vector3d anchor = Eigen::Map<const Eigen::Vector3d>(m->jnt_pos + 3 * joint);
    sweep_radii_[i] = SubtreeReach(m, m->jnt_bodyid[joint], anchor);
  }
  home_ = HomePoses::Make(robot);
  PlaceObstacles();
  // which arm joints move each arm geom: those on the geom's body or an ancestor of it
  moved_by_.assign(arm_geoms_.size(), {});
  for (size_t k = 0; k < arm_geoms_.size(); ++k) {
    std::vector<bool> moves(robot.dof(), false);
    for (int b = m->geom_bodyid[arm_geoms_[k]]; b > 0; b = m->body_parentid[b]) {
      for (int i = 0; i < robot.dof(); ++i) moves[i] = moves[i] || m->jnt_bodyid[joints_[i]] == b;
    }
    for (int i = 0; i < robot.dof(); ++i) {
      if (moves[i]) moved_by_[k].push_back(i);
    }
    const int count = static_cast<int>(moved_by_[k].size());
    const bool prefix =
        count <= kPrefixCapacity && (count == 0 || moved_by_[k].back() == count - 1);
    prefix_of_.push_back(prefix ? count : -1);
    longest_prefix_ = std::max(longest_prefix_, prefix_of_.back());
  }
}

CollisionChecker::~CollisionChecker() = default;

// the uncertain obstacles' geoms and reach at home
void CollisionChecker::PlaceObstacles() {
  const mjModel* m = robot_.model();
  if (robot_.uncertain_obstacles().empty() || !settings_.obstacle_uncertainty) return;
  DataPtr d = robot_.MakeData();
  mj_kinematics(m, d.get());
  home_geom_xpos_.assign(d->geom_xpos, d->geom_xpos + 3 * m->ngeom);
  home_geom_xmat_.assign(d->geom_xmat, d->geom_xmat + 9 * m->ngeom);
  for (const UncertainObstacle& o : robot_.uncertain_obstacles()) {
    ObstacleGeoms og;
    og.origin = Eigen::Map<const Eigen::Vector3d>(d->xpos + 3 * o.body);
    for (int g = 0; g < m->ngeom; ++g) {
      int b = m->geom_bodyid[g];
      while (b > 0 && b != o.body) b = m->body_parentid[b];
      if (b != o.body) continue;
      og.geoms.push_back(g);
      const Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(d->geom_xpos + 3 * g);
      og.reach = m->geom_type[g] == mjGEOM_PLANE
                     ? std::numeric_limits<double>::infinity()
                     : std::max(og.reach, (p - og.origin).norm() + m->geom_rbound[g]);
    }
    obstacles_.push_back(og);
  }
}

ObstacleShift CollisionChecker::ObstacleShiftOf(const std::vector<Eigen::Vector3d>& dp,
                                                const std::vector<double>& yaw) const {
  ObstacleShift shift;
  if (dp.size() != obstacles_.size() || yaw.size() != obstacles_.size()) {
    throw Error(fmt::format("CollisionChecker::ObstacleShiftOf: got {} translations and {} yaws "
                            "for {} uncertain obstacles",
                            dp.size(), yaw.size(), obstacles_.size()));
  }
  for (size_t k = 0; k < obstacles_.size(); ++k) {
    const ObstacleGeoms& o = obstacles_[k];
    const Eigen::Matrix3d R_z = Eigen::AngleAxisd(yaw[k], Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const double turn = std::abs(yaw[k]) > 0 ? std::abs(yaw[k]) * o.reach : 0;
    shift.motion = std::max(shift.motion, dp[k].norm() + turn);
    for (int g : o.geoms) {
      const Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(home_geom_xpos_.data() + 3 * g);
      const Eigen::Vector3d moved = o.origin + R_z * (p - o.origin) + dp[k];
      const Eigen::Matrix3d R = R_z * Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
                                          home_geom_xmat_.data() + 9 * g);
      shift.geoms.push_back(g);
      shift.xpos.insert(shift.xpos.end(), moved.data(), moved.data() + 3);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) shift.xmat.push_back(R(r, c));
      }
    }
  }
  return shift;
}

ObstacleShift CollisionChecker::ObstacleShiftFor(const double* z) const {
  const auto& obstacles = robot_.uncertain_obstacles();
  std::vector<Eigen::Vector3d> dp(obstacles_.size());
  std::vector<double> yaw(obstacles_.size());
  for (size_t k = 0; k < obstacles_.size(); ++k) {
    dp[k] = obstacles[k].position_std.cwiseProduct(Eigen::Vector3d(z + 4 * k));
    yaw[k] = obstacles[k].yaw_std * z[4 * k + 3];
  }
  return ObstacleShiftOf(dp, yaw);
}

void CollisionChecker::ApplyShift(mjData* d, const ObstacleShift& shift) {
  for (size_t i = 0; i < shift.geoms.size(); ++i) {
    mju_copy3(d->geom_xpos + 3 * shift.geoms[i], shift.xpos.data() + 3 * i);
    mju_copy(d->geom_xmat + 9 * shift.geoms[i], shift.xmat.data() + 9 * i, 9);
  }
}

void CollisionChecker::ArmKinematics(mjData* d, const Eigen::VectorXd& q) const {
  const mjModel* m = robot_.model();
  robot_.SetArm(d, q);
  bool at_home = home_ != nullptr;
  for (size_t k = 0; at_home && k < home_->other_qpos.size(); ++k) {
    at_home = d->qpos[home_->other_qpos[k]] == home_->qpos[home_->other_qpos[k]];
  }
  if (!at_home) {
    mj_kinematics(m, d);
    return;
  }
  const HomePoses& h = *home_;
  for (int g : h.other_geoms) {
    mju_copy3(d->geom_xpos + 3 * g, h.geom_xpos.data() + 3 * g);
    mju_copy(d->geom_xmat + 9 * g, h.geom_xmat.data() + 9 * g, 9);
  }
  // mj_kinematics' recursion, for the arm's bodies only
  for (int b : h.arm_bodies) {
    const int parent = m->body_parentid[b];
    const bool moved = robot_.IsArmBody(parent);
    const mjtNum* ppos = moved ? d->xpos + 3 * parent : h.xpos.data() + 3 * parent;
    const mjtNum* pquat = moved ? d->xquat + 4 * parent : h.xquat.data() + 4 * parent;
    const mjtNum* pmat = moved ? d->xmat + 9 * parent : h.xmat.data() + 9 * parent;
    mjtNum xpos[3], xquat[4];
    mju_rotVecMat(xpos, m->body_pos + 3 * b, pmat);
    mju_addTo3(xpos, ppos);
    mju_mulQuat(xquat, pquat, m->body_quat + 4 * b);
    for (int j = m->body_jntadr[b]; j >= 0 && j < m->body_jntadr[b] + m->body_jntnum[b]; ++j) {
      const int adr = m->jnt_qposadr[j];
      const mjtNum angle = d->qpos[adr] - m->qpos0[adr];
      mju_rotVecQuat(d->xaxis + 3 * j, m->jnt_axis + 3 * j, xquat);
      mju_rotVecQuat(d->xanchor + 3 * j, m->jnt_pos + 3 * j, xquat);
      mju_addTo3(d->xanchor + 3 * j, xpos);
      if (m->jnt_type[j] == mjJNT_SLIDE) {
        mju_addToScl3(xpos, d->xaxis + 3 * j, angle);
      } else {
        // rotate about the joint axis, then move the body so that the anchor stays put
        mjtNum turn[4], offset[3];
        mju_axisAngle2Quat(turn, m->jnt_axis + 3 * j, angle);
        mju_mulQuat(xquat, xquat, turn);
        mju_rotVecQuat(offset, m->jnt_pos + 3 * j, xquat);
        mju_sub3(xpos, d->xanchor + 3 * j, offset);
      }
    }
    mju_normalize4(xquat);
    mju_copy3(d->xpos + 3 * b, xpos);
    mju_copy4(d->xquat + 4 * b, xquat);
    mju_quat2Mat(d->xmat + 9 * b, xquat);
    mj_local2Global(d, d->xipos + 3 * b, d->ximat + 9 * b, m->body_ipos + 3 * b,
                    m->body_iquat + 4 * b, b, m->body_sameframe[b]);
  }
  for (int g : h.arm_body_geoms) {
    mj_local2Global(d, d->geom_xpos + 3 * g, d->geom_xmat + 9 * g, m->geom_pos + 3 * g,
                    m->geom_quat + 4 * g, m->geom_bodyid[g], m->geom_sameframe[g]);
  }
}

bool CollisionChecker::ArmContact(const mjContact& c) const {
  return arm_geom_[c.geom1] || arm_geom_[c.geom2];
}

bool CollisionChecker::AnyContact(const mjData* d) const {
  mjContact con[mjMAXCONPAIR];
  return VisitNearPairs(
      d, [](const PairGroup& group) { return group.margin; },
      [&](const GeomPair& pair, double) { return Collide(d, pair, pair.margin, con) > 0; });
}

bool CollisionChecker::InCollision(mjData* d, const Eigen::VectorXd& q) const {
  ArmKinematics(d, q);
  return AnyContact(d);
}

bool CollisionChecker::InCollision(mjData* d, const Eigen::VectorXd& q,
                                   const ObstacleShift& shift) const {
  ArmKinematics(d, q);
  ApplyShift(d, shift);
  return AnyContact(d);
}

bool CollisionChecker::InCollision(const Eigen::VectorXd& q) const {
  auto lease = pool_->Borrow();
  return InCollision(lease.get(), q);
}

std::string CollisionChecker::GeomName(int geom) const {
  const char* name = mj_id2name(robot_.model(), mjOBJ_GEOM, geom);
  return name ? std::string(name) : fmt::format("geom{}", geom);
}

std::string CollisionChecker::WhyInvalid(const Eigen::VectorXd& q, const std::string& what) const {
  try {
    robot_.CheckConfiguration(q, what);
  } catch (const Error& e) {
    return e.what();
  }
  const auto pairs = CollidingPairs(q);
  if (pairs.empty()) return "";
  std::string message = what + " is in collision:";
  for (const auto& p : pairs) message += " " + p.first + "--" + p.second;
  return message;
}

std::vector<std::pair<std::string, std::string>> CollisionChecker::CollidingPairs(
    const Eigen::VectorXd& q) const {
  const mjModel* m = robot_.model();
  auto lease = pool_->Borrow();
  mjData* d = lease.get();
  robot_.SetArm(d, q);
  mj_kinematics(m, d);
  mj_collision(m, d);
  std::vector<std::pair<std::string, std::string>> pairs;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    if (!ArmContact(c)) continue;
    const bool swap = !arm_geom_[c.geom1];
    auto pair = std::make_pair(GeomName(swap ? c.geom2 : c.geom1), GeomName(swap ? c.geom1 : c.geom2));
    if (std::find(pairs.begin(), pairs.end(), pair) == pairs.end()) pairs.push_back(pair);
  }
  return pairs;
}

std::vector<Proximity> CollisionChecker::Proximities(const Eigen::VectorXd& q,
                                                     double query_distance) const {
  if (!(query_distance >= 0) || query_distance > settings_.max_query_distance) {
    throw Error(
        fmt::format("CollisionChecker::Proximities: query distance {:g} m is outside [0, {:g}]",
                    query_distance, settings_.max_query_distance));
  }
  const mjModel* m = distance_model_.get();
  auto lease = distance_pool_->Borrow();
  mjData* d = lease.get();
  robot_.SetArm(d, q);
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_collision(m, d);

  // the closest contact of each geom pair
  std::map<std::pair<int, int>, int> closest;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    if (!ArmContact(c) || c.dist >= query_distance) continue;
    const auto key = std::make_pair(std::min(c.geom1, c.geom2), std::max(c.geom1, c.geom2));
    auto it = closest.find(key);
    if (it == closest.end() || c.dist < d->contact[it->second].dist) closest[key] = i;
  }

  std::vector<Proximity> result;
  result.reserve(closest.size());
  std::vector<mjtNum> jac1(3 * m->nv), jac2(3 * m->nv);
  for (const auto& entry : closest) {
    const mjContact& c = d->contact[entry.second];
    const bool swap = !arm_geom_[c.geom1];
    Proximity p;
    p.geom_arm = swap ? c.geom2 : c.geom1;
    p.geom_other = swap ? c.geom1 : c.geom2;
    p.distance = c.dist;
    const Eigen::Vector3d pos(c.pos[0], c.pos[1], c.pos[2]);
    const Eigen::Vector3d n12(c.frame[0], c.frame[1], c.frame[2]);  // from geom1 to geom2
    p.n_W = swap ? -n12 : n12;
    // mjContact.pos is the midpoint between the two surfaces
    p.p_WA = pos - 0.5 * c.dist * p.n_W;
    p.p_WB = pos + 0.5 * c.dist * p.n_W;
    // d(dist)/dq = n^T (J_B - J_A), each Jacobian at the nearest point fixed to its body
    mj_jac(m, d, jac1.data(), nullptr, p.p_WA.data(), m->geom_bodyid[p.geom_arm]);
    mj_jac(m, d, jac2.data(), nullptr, p.p_WB.data(), m->geom_bodyid[p.geom_other]);
    p.gradient.resize(robot_.dof());
    for (int i = 0; i < robot_.dof(); ++i) {
      const int col = robot_.dof_address()[i];
      double g = 0;
      for (int r = 0; r < 3; ++r) g += p.n_W[r] * (jac2[r * m->nv + col] - jac1[r * m->nv + col]);
      p.gradient[i] = g;
    }
    result.push_back(std::move(p));
  }
  std::sort(result.begin(), result.end(),
            [](const Proximity& a, const Proximity& b) { return a.distance < b.distance; });
  return result;
}

double CollisionChecker::MinDistance(const Eigen::VectorXd& q, double query_distance) const {
  if (!(query_distance >= 0) || query_distance > settings_.max_query_distance) {
    throw Error(
        fmt::format("CollisionChecker::MinDistance: query distance {:g} m is outside [0, {:g}]",
                    query_distance, settings_.max_query_distance));
  }
  auto lease = pool_->Borrow();
  return MinDistance(lease.get(), q, query_distance);
}

double CollisionChecker::MinDistance(mjData* d, const Eigen::VectorXd& q,
                                     double query_distance) const {
  ArmKinematics(d, q);
  mjContact con[mjMAXCONPAIR];
  double nearest = query_distance;
  VisitNearPairs(
      d, [&](const PairGroup&) { return query_distance; },
      [&](const GeomPair& pair, double margin) {
        const int n = Collide(d, pair, margin, con);
        for (int i = 0; i < n; ++i) nearest = std::min(nearest, con[i].dist);
        return false;
      });
  return nearest;
}

CollisionChecker::FreeRegion CollisionChecker::Clearance(mjData* d, const Eigen::VectorXd& q,
                                                        double query_distance) const {
  ArmKinematics(d, q);
  return RegionAt(d, q, query_distance);
}

CollisionChecker::FreeRegion CollisionChecker::Clearance(mjData* d, const Eigen::VectorXd& q,
                                                        double query_distance,
                                                        const ObstacleShift& shift) const {
  ArmKinematics(d, q);
  ApplyShift(d, shift);
  return RegionAt(d, q, query_distance);
}

// the region of q from d's geom poses and joint frames
CollisionChecker::FreeRegion CollisionChecker::RegionAt(mjData* d, const Eigen::VectorXd& q,
                                                       double query_distance) const {
  const mjModel* m = robot_.model();
  const int dof = robot_.dof();
  FreeRegion r;
  r.q = q;
  r.min_distance = query_distance;
  r.budget = Eigen::VectorXd::Constant(arm_geoms_.size(), query_distance);
  // pairs of two arm geoms (both move) are queried twice as far and split evenly
  mjContact con[mjMAXCONPAIR];
  auto margin_of = [&](const PairGroup& group) {
    return group.both_arm ? 2 * query_distance : query_distance;
  };
  VisitNearPairs(d, margin_of, [&](const GeomPair& pair, double margin) {
    const int n = Collide(d, pair, margin, con);
    for (int i = 0; i < n; ++i) {
      const double dist = con[i].dist;
      r.min_distance = std::min(r.min_distance, dist);
      for (int g : {pair.g1, pair.g2}) {
        if (arm_index_[g] >= 0) {
          double& b = r.budget[arm_index_[g]];
          b = std::min(b, pair.both_arm ? 0.5 * dist : dist);
        }
      }
    }
    return false;
  });
  r.rho = Eigen::MatrixXd::Zero(arm_geoms_.size(), dof);
  for (size_t k = 0; k < arm_geoms_.size(); ++k) {
    const int g = arm_geoms_[k];
    const Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(d->geom_xpos + 3 * g);
    for (int i : moved_by_[k]) {
      const int j = joints_[i];
      const Eigen::Vector3d a = Eigen::Map<const Eigen::Vector3d>(d->xanchor + 3 * j);
      const Eigen::Vector3d axis = Eigen::Map<const Eigen::Vector3d>(d->xaxis + 3 * j);
      r.rho(k, i) = (p - a).cross(axis).norm() + m->geom_rbound[g];
    }
  }
  return r;
}

double CollisionChecker::FreeStep(const FreeRegion& region, const Eigen::VectorXd& offset,
                                  const Eigen::VectorXd& direction, double at_least,
                                  double obstacle_motion) const {
  // the bound is increasing in every |dq_i| and |offset + t direction| <= |offset| + t |direction|,
  // so for each geom it is a quadratic c0 + c1 t + c2 t^2 in t
  LeadingJoints leading;
  leading.Fill(offset, direction, sweep_radii_, longest_prefix_);
  double tau = std::numeric_limits<double>::infinity();
  // tip first: the geoms that move most usually set tau, so later ones pass without a root
  for (int k = static_cast<int>(region.rho.rows()) - 1; k >= 0; --k) {
    double A0 = 0, A1 = 0;  // sum_i rho_ki |x_i| for x the offset and the direction
    PairTerms pair;
    if (const int L = prefix_of_[k]; L >= 0) {
      pair = leading.pair[L];
      for (int i = 0; i < L; ++i) {
        A0 += region.rho(k, i) * leading.a[i];
        A1 += region.rho(k, i) * leading.b[i];
      }
    } else {
      pair = PairTermsOf(moved_by_[k], offset, direction, sweep_radii_);
      for (int i : moved_by_[k]) {
        A0 += region.rho(k, i) * std::abs(offset[i]);
        A1 += region.rho(k, i) * std::abs(direction[i]);
      }
    }
    const double c0 = region.budget[k] - obstacle_motion - A0 - pair.B00;
    if (!(c0 > 0)) return std::max(at_least, 0.0);
    const double c1 = A1 + pair.B01, c2 = pair.B11;
    // this geom's t, the largest with c1 t + c2 t^2 <= c0, is below at_least (the answer is
    // at_least) or at least tau (no change) when the quadratic says so, without the root
    auto allows = [&](double t) { return c1 * t + c2 * t * t <= c0; };
    if (at_least > 0 && !allows(at_least)) return at_least;
    if (std::isfinite(tau) && allows(tau)) continue;
    tau = c2 > 0 ? 2 * c0 / (c1 + std::sqrt(c1 * c1 + 4 * c2 * c0))
                 : (c1 > 0 ? c0 / c1 : std::numeric_limits<double>::infinity());
  }
  return std::max(at_least, tau);
}

int CollisionChecker::EdgeStates(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1,
                                 double resolution) const {
  if (!(resolution > 0)) {
    throw Error(
        fmt::format("CollisionChecker::CheckEdge: resolution must be > 0 m, got {:g}", resolution));
  }
  const double sweep = sweep_radii_.dot((q1 - q0).cwiseAbs());
  return 1 + std::max(1, static_cast<int>(std::ceil(sweep / resolution)));
}

EdgeCheck CollisionChecker::CheckEdge(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1,
                                      double resolution) const {
  return CheckEdge(q0, q1, resolution, ObstacleShift{});
}

EdgeCheck CollisionChecker::CheckEdge(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1,
                                      double resolution, const ObstacleShift& shift) const {
  const int states = EdgeStates(q0, q1, resolution);
  const int segments = states - 1;
  auto lease = pool_->Borrow();
  mjData* d = lease.get();
  EdgeCheck result;
  // ends first, then interior states in bisection order so that collisions are found early
  auto check = [&](int k) {
    ++result.states_checked;
    const double s = static_cast<double>(k) / segments;
    if (InCollision(d, q0 + s * (q1 - q0), shift)) {
      result.valid = false;
      result.first_hit = s;
      return true;
    }
    return false;
  };
  if (check(0) || check(segments)) return result;
  int stride = 1;
  while (stride < segments) stride *= 2;
  // van der Corput order: midpoints of ever finer halvings, each interior state once
  for (; stride > 1; stride /= 2) {
    for (int k = stride / 2; k < segments; k += stride) {
      if (check(k)) return result;
    }
  }
  return result;
}

}  // namespace pchekov
