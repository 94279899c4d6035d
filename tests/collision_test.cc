#include "pchekov/collision.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "pchekov/error.h"
#include "pchekov/io.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::TempFile;

// --- independent analytic distances between MuJoCo geoms, from their world poses -----------

double TernaryMin(const std::function<double(double)>& f) {
  double lo = 0, hi = 1;
  for (int i = 0; i < 100; ++i) {
    const double a = lo + (hi - lo) / 3, b = hi - (hi - lo) / 3;
    (f(a) < f(b) ? hi : lo) = (f(a) < f(b) ? b : a);
  }
  return f(0.5 * (lo + hi));
}

struct Shape {
  int type;
  Eigen::Vector3d a, b;  // segment (sphere: a == b) or box centre / plane point in a
  double radius = 0;
  Eigen::Matrix3d R;     // world rotation of the geom frame
  Eigen::Vector3d half;  // box half-sizes
};

Shape ShapeOf(const mjModel* m, const mjData* d, int g) {
  Shape s;
  s.type = m->geom_type[g];
  const Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(d->geom_xpos + 3 * g);
  s.R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->geom_xmat + 9 * g);
  const double* size = m->geom_size + 3 * g;
  s.a = s.b = p;
  if (s.type == mjGEOM_SPHERE) s.radius = size[0];
  if (s.type == mjGEOM_CAPSULE) {
    s.radius = size[0];
    s.a = p - size[1] * s.R.col(2);
    s.b = p + size[1] * s.R.col(2);
  }
  if (s.type == mjGEOM_BOX) s.half << size[0], size[1], size[2];
  return s;
}

// signed distance from a point to a box (negative inside)
double PointBox(const Eigen::Vector3d& p_W, const Shape& box) {
  const Eigen::Vector3d p = box.R.transpose() * (p_W - box.a);
  const Eigen::Vector3d q = p.cwiseAbs() - box.half;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

double PointSegment(const Eigen::Vector3d& p, const Shape& s) {
  const Eigen::Vector3d ab = s.b - s.a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - s.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (s.a + t * ab)).norm();
}

// analytic signed distance; arm geom `s` is a sphere or capsule
double AnalyticDistance(const Shape& s, const Shape& o) {
  auto on_s = [&](double t) -> Eigen::Vector3d { return s.a + t * (s.b - s.a); };
  switch (o.type) {
    case mjGEOM_SPHERE:
    case mjGEOM_CAPSULE:
      return TernaryMin([&](double t) { return PointSegment(on_s(t), o); }) - s.radius - o.radius;
    case mjGEOM_BOX:
      return TernaryMin([&](double t) { return PointBox(on_s(t), o); }) - s.radius;
    case mjGEOM_PLANE: {
      const Eigen::Vector3d n = o.R.col(2);
      return std::min(n.dot(s.a - o.a), n.dot(s.b - o.a)) - s.radius;
    }
  }
  ADD_FAILURE() << "unsupported geom type " << o.type;
  return 0;
}

struct PairCase {
  std::string name;
  std::string probe;      // attributes of the arm's probe geom
  std::string obstacle;   // world geom, named "obstacle"
  double exact_above;     // the analytic formula is exact for distances above this (m)
};

std::vector<PairCase> PairCases() {
  const std::string capsule = R"(type="capsule" fromto="0 0 0 0.12 0 0" size="0.03")";
  const std::string sphere = R"(type="sphere" pos="0.04 0 0" size="0.05")";
  const std::string box = R"(<geom name="obstacle" type="box" pos="0.25 0.25 0.2" euler="0.3 0.2 0.5" size="0.1 0.15 0.05"/>)";
  // a table-like slab, whose bounding sphere is far looser than the box itself
  const std::string slab = R"(<geom name="obstacle" type="box" pos="0.15 0.1 -0.08" euler="0.4 0.3 0.2" size="0.5 0.4 0.02"/>)";
  const std::string cap = R"(<geom name="obstacle" type="capsule" fromto="0.3 -0.3 -0.2 0.2 0.3 0.4" size="0.04"/>)";
  const std::string ball = R"(<geom name="obstacle" type="sphere" pos="0.3 -0.2 0.3" size="0.08"/>)";
  const std::string plane = R"(<geom name="obstacle" type="plane" pos="0 0 -0.2" size="2 2 0.1"/>)";
  // penetration depths are compared only where the formula is the true depth: a capsule's
  // axis-to-box distance is not its depth, and MuJoCo reports -r for a sphere centre inside a box
  const double any = -1e9;
  return {
      {"capsule_box", capsule, box, 0.0},       {"capsule_capsule", capsule, cap, any},
      {"capsule_sphere", capsule, ball, any},   {"capsule_plane", capsule, plane, any},
      {"sphere_box", sphere, box, -0.05},       {"sphere_capsule", sphere, cap, any},
      {"sphere_sphere", sphere, ball, any},     {"sphere_plane", sphere, plane, any},
      {"capsule_slab", capsule, slab, 0.0},     {"sphere_slab", sphere, slab, -0.05},
  };
}

Eigen::VectorXd RandomConfiguration(const Robot& robot, std::mt19937_64& rng) {
  Eigen::VectorXd q(robot.dof());
  for (int i = 0; i < robot.dof(); ++i) {
    q[i] = std::uniform_real_distribution<double>(robot.lower_limits()[i],
                                                  robot.upper_limits()[i])(rng);
  }
  return q;
}

const Proximity* FindPair(const std::vector<Proximity>& ps, int arm, int other) {
  for (const auto& p : ps) {
    if (p.geom_arm == arm && p.geom_other == other) return &p;
  }
  return nullptr;
}

class PairDistance : public ::testing::TestWithParam<PairCase> {};

TEST_P(PairDistance, MatchesAnalyticDistanceAndSign) {
  const PairCase& c = GetParam();
  TempFile file(ProbeArmXml(c.probe, c.obstacle));
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  const mjModel* m = robot.model();
  const int probe = mj_name2id(m, mjOBJ_GEOM, "probe");
  const int obstacle = mj_name2id(m, mjOBJ_GEOM, "obstacle");
  DataPtr d = robot.MakeData();
  std::mt19937_64 rng(7);
  const double query = 0.3;
  int separated = 0, penetrating = 0;
  for (int k = 0; k < 400; ++k) {
    const Eigen::VectorXd q = RandomConfiguration(robot, rng);
    robot.SetArm(d.get(), q);
    mj_kinematics(m, d.get());
    const double expected = AnalyticDistance(ShapeOf(m, d.get(), probe), ShapeOf(m, d.get(), obstacle));
    const auto proximities = checker.Proximities(q, query);
    const Proximity* p = FindPair(proximities, probe, obstacle);
    const bool collides = checker.InCollision(q);
    // c(q)'s own narrow phase, behind its bounding-volume tests, finds what mj_collision finds
    EXPECT_NEAR(checker.MinDistance(q, query), p ? std::min(query, p->distance) : query, 1e-9)
        << c.name << " at k=" << k;
    if (expected < query - 1e-6) {
      ASSERT_NE(p, nullptr) << c.name << ": pair missing at analytic distance " << expected;
      EXPECT_EQ(p->distance < 0, collides) << c.name << " d=" << p->distance;
      EXPECT_EQ(expected < 0, collides) << c.name << " analytic d=" << expected;
      if (expected > c.exact_above) {
        EXPECT_NEAR(p->distance, expected, 1e-6) << c.name << " at k=" << k;
        // the nearest points are the stated distance apart along the normal
        EXPECT_NEAR((p->p_WB - p->p_WA).dot(p->n_W), p->distance, 1e-9);
        EXPECT_NEAR(p->n_W.norm(), 1.0, 1e-9);
      }
      (expected > 0 ? separated : penetrating)++;
    } else if (expected > query + 1e-6) {
      EXPECT_EQ(p, nullptr) << c.name << ": pair reported beyond the query distance";
      EXPECT_FALSE(collides);
    }
  }
  // the random configurations cover both sides of contact
  EXPECT_GT(separated, 20) << c.name;
  EXPECT_GT(penetrating, 5) << c.name;
}

TEST_P(PairDistance, GradientMatchesCentralDifferences) {
  const PairCase& c = GetParam();
  TempFile file(ProbeArmXml(c.probe, c.obstacle));
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  const int probe = mj_name2id(robot.model(), mjOBJ_GEOM, "probe");
  const int obstacle = mj_name2id(robot.model(), mjOBJ_GEOM, "obstacle");
  std::mt19937_64 rng(11);
  int tested = 0;
  for (int k = 0; k < 2000 && tested < 30; ++k) {
    const Eigen::VectorXd q = RandomConfiguration(robot, rng);
    const Proximity* p0 = nullptr;
    const auto ps = checker.Proximities(q, 0.3);
    p0 = FindPair(ps, probe, obstacle);
    if (!p0 || p0->distance < 0.01 || p0->distance > 0.25) continue;
    const double h = 1e-6;
    bool smooth = true;
    Eigen::VectorXd fd(robot.dof());
    for (int i = 0; i < robot.dof() && smooth; ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const auto pp = checker.Proximities(qp, 0.3);
      const auto pm = checker.Proximities(qm, 0.3);
      const Proximity* a = FindPair(pp, probe, obstacle);
      const Proximity* b = FindPair(pm, probe, obstacle);
      if (!a || !b) {
        smooth = false;
      } else {
        fd[i] = (a->distance - b->distance) / (2 * h);
      }
    }
    if (!smooth) continue;
    ++tested;
    for (int i = 0; i < robot.dof(); ++i) {
      EXPECT_NEAR(p0->gradient[i], fd[i], 1e-5) << c.name << " joint " << i << " k=" << k;
    }
  }
  EXPECT_GE(tested, 30) << c.name;
}

INSTANTIATE_TEST_SUITE_P(AllPairTypes, PairDistance, ::testing::ValuesIn(PairCases()),
                         [](const auto& info) { return info.param.name; });

TEST(CollisionChecker, RejectsQueryDistanceOutsideRange) {
  TempFile file(ProbeArmXml(R"(type="sphere" size="0.05")", ""));
  const Robot robot = Robot::Load(file.path());
  CollisionSettings settings;
  settings.max_query_distance = 0.2;
  const CollisionChecker checker(robot, settings);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  EXPECT_THROW(checker.Proximities(q, 0.5), Error);
  EXPECT_THROW(checker.Proximities(q, -0.1), Error);
  EXPECT_NO_THROW(checker.Proximities(q, 0.2));
  EXPECT_THROW(checker.CheckEdge(q, q, 0.0), Error);
}

// a thin plate between two configurations that both miss it: the edge check must find it
TEST(CollisionChecker, EdgeCheckCatchesThinObstacleBetweenFreeEnds) {
  // the probe sphere (r = 0.01) swings on a 0.4 m arm about z; a 4 mm plate stands at angle 0
  TempFile file(ProbeArmXml(R"(type="sphere" size="0.01")",
                            R"(<geom name="plate" type="box" pos="0.4 0 0.1" size="0.05 0.002 0.05"/>)"));
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(7), q1 = Eigen::VectorXd::Zero(7);
  q0[0] = -0.3;
  q1[0] = 0.3;
  ASSERT_FALSE(checker.InCollision(q0));
  ASSERT_FALSE(checker.InCollision(q1));
  ASSERT_TRUE(checker.InCollision(Eigen::VectorXd::Zero(7)));
  // a 1 cm resolution is finer than the 2.4 cm the sphere + plate occupy along the swing
  const EdgeCheck fine = checker.CheckEdge(q0, q1, 0.01);
  EXPECT_FALSE(fine.valid);
  EXPECT_NEAR(fine.first_hit, 0.5, 0.05);
  // states 0.2 rad apart step over the plate: it is thin enough to need the guarantee
  // (sweep bound 0.51 m * 0.6 rad = 0.306 m, so 0.11 m gives 3 segments)
  const EdgeCheck coarse = checker.CheckEdge(q0, q1, 0.11);
  EXPECT_TRUE(coarse.valid);
  EXPECT_EQ(coarse.states_checked, 4);
  // the free half of the swing passes
  const EdgeCheck free_half = checker.CheckEdge(q0, Eigen::VectorXd::Zero(7) + (q0 * 0.3), 0.01);
  EXPECT_TRUE(free_half.valid);
}

TEST(CollisionChecker, SweepRadiusBoundsEveryPointsMotion) {
  TempFile file(ProbeArmXml(R"(type="capsule" fromto="0 0 0 0.12 0 0" size="0.03")", ""));
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  const mjModel* m = robot.model();
  const int probe = mj_name2id(m, mjOBJ_GEOM, "probe");
  DataPtr d0 = robot.MakeData(), d1 = robot.MakeData();
  std::mt19937_64 rng(3);
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd q0 = RandomConfiguration(robot, rng);
    Eigen::VectorXd dq = Eigen::VectorXd::Zero(7);
    dq[k % 7] = 1e-3;
    robot.SetArm(d0.get(), q0);
    robot.SetArm(d1.get(), q0 + dq);
    mj_kinematics(m, d0.get());
    mj_kinematics(m, d1.get());
    // both capsule end-cap tips move less than the bound
    for (double sign : {-1.0, 1.0}) {
      auto tip = [&](const mjData* d) {
        const Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(d->geom_xpos + 3 * probe);
        const Eigen::Vector3d z(d->geom_xmat[9 * probe + 2], d->geom_xmat[9 * probe + 5],
                                d->geom_xmat[9 * probe + 8]);
        return Eigen::Vector3d(p + sign * (m->geom_size[3 * probe + 1] + 0.03) * z);
      };
      EXPECT_LE((tip(d1.get()) - tip(d0.get())).norm(), checker.sweep_radii()[k % 7] * 1e-3 * 1.001);
    }
  }
  // radii shrink from the shoulder out: a later joint moves less of the arm
  for (int i = 1; i < 7; ++i) EXPECT_LE(checker.sweep_radii()[i], checker.sweep_radii()[i - 1] + 1e-12);
}

// c(q) tests only the arm's geom pairs with MuJoCo's narrow phase, skipping the pairs of bodies
// whose bounding spheres are apart: it must give the same answer as the full mj_collision, and
// MinDistance and Clearance the same distance as Proximities (margin model)
class SceneAgreement : public ::testing::TestWithParam<std::string> {};

TEST_P(SceneAgreement, InCollisionAndMinDistanceMatchFullMujocoCollision) {
  const Robot robot = Robot::Load(std::string(PCHEKOV_SOURCE_DIR) + "/scenes/" + GetParam());
  const CollisionChecker checker(robot);
  const mjModel* m = robot.model();
  DataPtr d = robot.MakeData();
  std::mt19937_64 rng(11);
  int colliding = 0, near = 0;
  const int count = 4000;
  for (int k = 0; k < count; ++k) {
    // half uniform over the limits, half close to the home pose where contacts are rarer
    Eigen::VectorXd q = RandomConfiguration(robot, rng);
    if (k % 2) q = robot.HomeArm() + 0.3 * (q - robot.HomeArm());
    robot.SetArm(d.get(), q);
    mj_kinematics(m, d.get());
    mj_collision(m, d.get());
    bool full = false;
    for (int i = 0; i < d->ncon; ++i) {
      const mjContact& c = d->contact[i];
      full |= robot.IsArmBody(m->geom_bodyid[c.geom1]) || robot.IsArmBody(m->geom_bodyid[c.geom2]);
    }
    ASSERT_EQ(checker.InCollision(q), full) << "configuration " << k;
    colliding += full;
    const auto proximities = checker.Proximities(q, 0.1);
    const double expected = proximities.empty() ? 0.1 : proximities.front().distance;
    ASSERT_NEAR(checker.MinDistance(q, 0.1), expected, 1e-9) << "configuration " << k;
    ASSERT_NEAR(checker.Clearance(d.get(), q, 0.1).min_distance, expected, 1e-9)
        << "configuration " << k;
    near += !proximities.empty();
  }
  // both outcomes were exercised (the iiwa at its shelf collides in about a tenth)
  EXPECT_GT(colliding, count / 20);
  EXPECT_LT(colliding, count - count / 20);
  EXPECT_GT(near, colliding);
  EXPECT_GT(checker.pair_count(), 0);
}

// the queries on a caller's mjData recompute only the arm's bodies while the rest of the scene
// is at home: every geom pose, joint axis and anchor must be what mj_kinematics gives, and
// a scene moved away from home (here the other arm) must be seen as it is
TEST_P(SceneAgreement, QueriesLeaveTheKinematicsOfMjKinematics) {
  const Robot robot = Robot::Load(std::string(PCHEKOV_SOURCE_DIR) + "/scenes/" + GetParam());
  const CollisionChecker checker(robot);
  const mjModel* m = robot.model();
  DataPtr fast = robot.MakeData(), full = robot.MakeData();
  std::mt19937_64 rng(5);
  auto expect_same_poses = [&](int k) {
    mj_kinematics(m, full.get());
    double worst = 0;
    for (int i = 0; i < 3 * m->ngeom; ++i) worst = std::max(worst, std::abs(fast->geom_xpos[i] - full->geom_xpos[i]));
    for (int i = 0; i < 9 * m->ngeom; ++i) worst = std::max(worst, std::abs(fast->geom_xmat[i] - full->geom_xmat[i]));
    for (int j : {0, 3, 6}) {  // arm joints s0, e1, w2
      int joint = -1;
      for (int i = 0; i < m->njnt; ++i) {
        if (m->jnt_qposadr[i] == robot.qpos_address()[j]) joint = i;
      }
      for (int r = 0; r < 3; ++r) {
        worst = std::max(worst, std::abs(fast->xaxis[3 * joint + r] - full->xaxis[3 * joint + r]));
        worst = std::max(worst, std::abs(fast->xanchor[3 * joint + r] - full->xanchor[3 * joint + r]));
      }
    }
    EXPECT_LT(worst, 1e-12) << "configuration " << k;
  };
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd q = RandomConfiguration(robot, rng);
    robot.SetArm(full.get(), q);
    switch (k % 3) {
      case 0: checker.InCollision(fast.get(), q); break;
      case 1: checker.MinDistance(fast.get(), q, 0.05); break;
      default: checker.Clearance(fast.get(), q, 0.05); break;
    }
    expect_same_poses(k);
  }
  // another joint away from home (in scenes that have one: Baxter's): the query sees it
  int other = -1;
  for (int a = 0; a < m->nq && other < 0; ++a) {
    bool arm = false;
    for (int i : robot.qpos_address()) arm |= i == a;
    if (!arm) other = a;
  }
  if (other < 0) {
    EXPECT_EQ(m->nq, robot.dof());  // the arm is the scene's only mechanism
    return;
  }
  fast->qpos[other] += 0.3;
  full->qpos[other] += 0.3;
  const Eigen::VectorXd q = RandomConfiguration(robot, rng);
  robot.SetArm(full.get(), q);
  checker.InCollision(fast.get(), q);
  expect_same_poses(-1);
}

INSTANTIATE_TEST_SUITE_P(Scenes, SceneAgreement,
                         ::testing::Values("tabletop_pole.xml", "tabletop_container.xml",
                                           "tabletop_pole_left.xml", "iiwa_shelf.xml",
                                           "tabletop_pole_uncertain.xml"),
                         [](const auto& info) {
                           std::string name = info.param;
                           return name.substr(0, name.size() - 4);  // without ".xml"
                         });

// one joint turning: the probe sphere's points are at most 0.4 m + r from the s0 axis, so the
// free stretch is its clearance over that lever arm
TEST(CollisionChecker, FreeStepOfOneJointIsClearanceOverLeverArm) {
  const double r = 0.02;
  TempFile file(ProbeArmXml(R"(type="sphere" size="0.02")",
                            R"(<geom name="wall" type="box" pos="0.4 0.3 0.1" size="0.2 0.01 0.2"/>)"));
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  DataPtr d = robot.MakeData();
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  const auto region = checker.Clearance(d.get(), q, 0.5);
  const double clearance = 0.3 - 0.01 - r;  // wall face at y = 0.29, sphere centre at y = 0
  EXPECT_NEAR(region.min_distance, clearance, 1e-9);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(7);
  u[0] = 1;
  const double tau = checker.FreeStep(region, Eigen::VectorXd::Zero(7), u);
  EXPECT_NEAR(tau, clearance / (0.4 + r), 1e-9);
  // an offset already used up half the clearance: half the step is left
  const double half = checker.FreeStep(region, 0.5 * tau * u, u);
  EXPECT_NEAR(half, 0.5 * tau, 1e-9);
  // covered states with no direction: an infinite step; uncovered: zero
  EXPECT_TRUE(std::isinf(checker.FreeStep(region, 0.5 * tau * u, Eigen::VectorXd::Zero(7))));
  EXPECT_EQ(checker.FreeStep(region, 2 * tau * u, Eigen::VectorXd::Zero(7)), 0.0);
  // the swing does hit the wall: the bound is not vacuous
  EXPECT_TRUE(checker.InCollision(q + 0.8 * u));
}

// FreeStep's bound as collision.h states it, geom by geom from the region's public fields: the
// joints that move geom k are those with rho(k, i) > 0 (rho includes the geom's radius)
double ReferenceFreeStep(const CollisionChecker::FreeRegion& region, const Eigen::VectorXd& radii,
                         const Eigen::VectorXd& offset, const Eigen::VectorXd& direction) {
  double tau = std::numeric_limits<double>::infinity();
  const Eigen::VectorXd a = offset.cwiseAbs(), b = direction.cwiseAbs();
  for (int k = 0; k < region.rho.rows(); ++k) {
    // the bound at t: sum_i rho_i x_i + 1/2 sum_i x_i sum_{j > i} R_j x_j, x = a + t b
    double c0 = region.budget[k], c1 = 0, c2 = 0;
    for (int i = 0; i < radii.size(); ++i) {
      if (region.rho(k, i) <= 0) continue;
      c0 -= region.rho(k, i) * a[i];
      c1 += region.rho(k, i) * b[i];
      for (int j = i + 1; j < radii.size(); ++j) {
        if (region.rho(k, j) <= 0) continue;
        c0 -= 0.5 * a[i] * radii[j] * a[j];
        c1 += 0.5 * (a[i] * radii[j] * b[j] + b[i] * radii[j] * a[j]);
        c2 += 0.5 * b[i] * radii[j] * b[j];
      }
    }
    if (c0 <= 0) return 0;
    const double t = c2 > 0 ? (-c1 + std::sqrt(c1 * c1 + 4 * c2 * c0)) / (2 * c2)
                            : (c1 > 0 ? c0 / c1 : std::numeric_limits<double>::infinity());
    tau = std::min(tau, t);
  }
  return tau;
}

// the bound is exact: every state of a proven stretch is free, for random starts, offsets and
// directions, and FreeStep is the reference's
void ExpectFreeStepProvesOnlyFreeStates(const Robot& robot) {
  const CollisionChecker checker(robot);
  DataPtr d = robot.MakeData();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  int stretches = 0;
  double loose_sum = 0, tight_sum = 0;
  for (int k = 0; k < 400; ++k) {
    const Eigen::VectorXd q = robot.HomeArm() + 0.4 * (RandomConfiguration(robot, rng) - robot.HomeArm());
    if (checker.InCollision(q)) continue;
    Eigen::VectorXd u(7), offset(7);
    for (int i = 0; i < 7; ++i) {
      u[i] = 0.3 * normal(rng);
      offset[i] = 0.01 * normal(rng);
    }
    const auto region = checker.Clearance(d.get(), q, 0.1);
    ASSERT_NEAR(region.min_distance, checker.MinDistance(q, 0.1), 1e-12);
    const double exact = checker.FreeStep(region, offset, u);
    ASSERT_NEAR(exact, ReferenceFreeStep(region, checker.sweep_radii(), offset, u),
                1e-9 * std::max(1.0, exact))
        << "configuration " << k;
    // a lower limit raises the answer to it and leaves a larger one as it is
    for (double at_least : {0.0, 0.5 * exact, exact, 2 * exact + 1e-3}) {
      ASSERT_EQ(checker.FreeStep(region, offset, u, at_least), std::max(at_least, exact))
          << "configuration " << k << ", at_least " << at_least;
    }
    const double tau = std::min(1.0, exact);
    if (tau <= 0) continue;
    ++stretches;
    for (int i = 0; i <= 50; ++i) {
      const Eigen::VectorXd x = q + offset + (tau * i / 50) * u;
      ASSERT_FALSE(checker.InCollision(x)) << "configuration " << k << " at t = " << tau * i / 50;
    }
    // against the sweep-radius bound from q's own clearance
    const double from_q = checker.FreeStep(region, Eigen::VectorXd::Zero(7), u);
    loose_sum += region.min_distance / checker.sweep_radii().dot(u.cwiseAbs());
    tight_sum += std::min(from_q, 10.0);
  }
  EXPECT_GT(stretches, 100);
  // the per-geom bound is tighter on average than the whole-arm sweep bound
  EXPECT_GT(tight_sum, loose_sum);
}

TEST_P(SceneAgreement, FreeStepProvesOnlyFreeStates) {
  ExpectFreeStepProvesOnlyFreeStates(
      Robot::Load(std::string(PCHEKOV_SOURCE_DIR) + "/scenes/" + GetParam()));
}

// the same with the arm's joints declared tip first: geoms near the base are then moved by the
// last joints of the declaration, which FreeStep sums joint by joint (not as leading joints)
TEST(CollisionChecker, FreeStepProvesOnlyFreeStatesWithTheJointsDeclaredTipFirst) {
  std::string robot_xml =
      test::ReplaceFirst(ReadFile(test::SourcePath("models/baxter/baxter.xml")),
                         "right_s0 right_s1 right_e0 right_e1 right_w0 right_w1 right_w2",
                         "right_w2 right_w1 right_w0 right_e1 right_e0 right_s1 right_s0");
  robot_xml =
      test::ReplaceFirst(robot_xml, "right:velocity_limits\" data=\"1.5 1.5 1.5 1.5 4.0 4.0 4.0",
                         "right:velocity_limits\" data=\"4.0 4.0 4.0 1.5 1.5 1.5 1.5");
  const TempFile robot_file(robot_xml);
  // both files are in /tmp, and an include is relative to the including file
  const TempFile scene_file(test::ReplaceFirst(
      ReadFile(test::SourcePath("scenes/tabletop_pole.xml")), "../models/baxter/baxter.xml",
      robot_file.path().substr(robot_file.path().rfind('/') + 1)));
  ExpectFreeStepProvesOnlyFreeStates(Robot::Load(scene_file.path()));
}

// a lease gives its mjData back: the next borrow gets the same one; two leases
// at once are two; a lent mjData answers as one of MakeData's
TEST(CollisionChecker, LentDataIsReusedAndAnswersAsMadeData) {
  const Robot robot = Robot::Load(std::string(PCHEKOV_SOURCE_DIR) + "/scenes/tabletop_pole.xml");
  const CollisionChecker checker(robot);
  mjData* first = nullptr;
  {
    const CollisionChecker::DataLease lease = checker.BorrowData();
    first = lease.get();
    ASSERT_NE(first, nullptr);
    const CollisionChecker::DataLease other = checker.BorrowData();
    EXPECT_NE(other.get(), first);
  }
  const CollisionChecker::DataLease again = checker.BorrowData();
  EXPECT_EQ(again.get(), first);  // the last given back is the first lent again
  DataPtr made = robot.MakeData();
  std::mt19937_64 rng(3);
  int hits = 0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd q = RandomConfiguration(robot, rng);
    const bool expected = checker.InCollision(made.get(), q);
    ASSERT_EQ(checker.InCollision(again.get(), q), expected) << "configuration " << k;
    hits += expected;
  }
  EXPECT_GT(hits, 0);
  EXPECT_LT(hits, 200);
}

TEST(CollisionChecker, RefusesExplicitContactPairs) {
  // an explicit <pair> between the probe and the ball
  std::string xml = ProbeArmXml(R"(type="sphere" size="0.05")",
                                R"(<geom name="ball" type="sphere" pos="1 1 1" size="0.1"/>)");
  xml.replace(xml.rfind("</mujoco>"), 9,
              R"(<contact><pair geom1="probe" geom2="ball"/></contact></mujoco>)");
  TempFile with_pair(xml);
  const Robot robot = Robot::Load(with_pair.path());
  try {
    const CollisionChecker checker(robot);
    FAIL() << "expected pchekov::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("<pair>"), std::string::npos) << e.what();
  }
}

// --- uncertain obstacles ------------------------------------------------------------------

// the probe arm beside a pole with a cap on it, both uncertain in position and yaw
std::string UncertainPoleScene() {
  return ProbeArmXml(R"(type="capsule" size="0.03" fromto="-0.04 0 0 0.04 0 0")", R"(
    <body name="pole" pos="0.38 0.05 0" euler="0 0 0.3">
      <geom name="pole_geom" type="box" pos="0.02 0 0" size="0.02 0.06 0.3"/>
      <body name="cap" pos="0 0 0.3"><geom name="cap_geom" type="capsule" size="0.03 0.05"/></body>
    </body>
)", R"(
    <numeric name="pchekov:obstacle:pole:position_std" data="0.05"/>
    <numeric name="pchekov:obstacle:pole:yaw_std" data="0.5"/>
)");
}

// c(q) with the pole moved by dp and turned by yaw about world z, from a copy of the model with
// the body's pose changed and MuJoCo's own kinematics and collision
bool MovedModelCollides(const Robot& robot, const Eigen::VectorXd& q, const Eigen::Vector3d& dp,
                        double yaw) {
  ModelPtr m(mj_copyModel(nullptr, robot.model()), mj_deleteModel);
  const int b = mj_name2id(m.get(), mjOBJ_BODY, "pole");
  for (int i = 0; i < 3; ++i) m->body_pos[3 * b + i] += dp[i];
  mjtNum turn[4], quat[4];
  const mjtNum z[3] = {0, 0, 1};
  mju_axisAngle2Quat(turn, z, yaw);
  mju_mulQuat(quat, turn, m->body_quat + 4 * b);
  mju_copy4(m->body_quat + 4 * b, quat);
  DataPtr d(mj_makeData(m.get()), mj_deleteData);
  mju_copy(d->qpos, robot.home_qpos().data(), m->nq);
  robot.SetArm(d.get(), q);
  mj_kinematics(m.get(), d.get());
  mj_collision(m.get(), d.get());
  for (int i = 0; i < d->ncon; ++i) {
    if (robot.IsArmBody(m->geom_bodyid[d->contact[i].geom1]) ||
        robot.IsArmBody(m->geom_bodyid[d->contact[i].geom2])) {
      return true;
    }
  }
  return false;
}

TEST(CollisionChecker, ShiftedObstacleCollidesWhereTheMovedModelDoes) {
  TempFile file(UncertainPoleScene());
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  ASSERT_EQ(checker.obstacle_inputs(), 4);
  DataPtr d = robot.MakeData();
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  int hits = 0, changed = 0;
  for (int k = 0; k < 600; ++k) {
    Eigen::VectorXd q(7);
    for (int i = 0; i < 7; ++i) q[i] = 0.3 * normal(rng);
    double z[4];
    for (double& x : z) x = normal(rng);
    const ObstacleShift shift = checker.ObstacleShiftFor(z);
    const Eigen::Vector3d dp = 0.05 * Eigen::Vector3d(z[0], z[1], z[2]);
    const bool expected = MovedModelCollides(robot, q, dp, 0.5 * z[3]);
    ASSERT_EQ(checker.InCollision(d.get(), q, shift), expected) << "sample " << k;
    // the shift does not outlive its call
    ASSERT_EQ(checker.InCollision(d.get(), q), checker.InCollision(q)) << "sample " << k;
    hits += expected;
    changed += expected != checker.InCollision(q);
  }
  // both outcomes occur, and the shift changes some
  EXPECT_GT(hits, 30);
  EXPECT_LT(hits, 570);
  EXPECT_GT(changed, 20);
}

TEST(CollisionChecker, ObstacleShiftMotionBoundsEverySurfacePoint) {
  TempFile file(UncertainPoleScene());
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  const ObstacleShift none = checker.ObstacleShiftOf({Eigen::Vector3d::Zero()}, {0.0});
  EXPECT_EQ(none.motion, 0);
  const ObstacleShift shift = checker.ObstacleShiftOf({Eigen::Vector3d(0.01, -0.02, 0.02)}, {0.1});
  ASSERT_EQ(shift.geoms.size(), 2u);  // the pole's geom and its cap's
  DataPtr d = robot.MakeData();
  mj_kinematics(robot.model(), d.get());
  double moved = 0;  // of the geoms' box corners and capsule ends, an inner bound
  for (size_t i = 0; i < shift.geoms.size(); ++i) {
    const int g = shift.geoms[i];
    const Eigen::Vector3d p0 = Eigen::Map<const Eigen::Vector3d>(d->geom_xpos + 3 * g);
    const Eigen::Vector3d p1 = Eigen::Map<const Eigen::Vector3d>(shift.xpos.data() + 3 * i);
    const Eigen::Matrix3d R0 = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->geom_xmat + 9 * g);
    const Eigen::Matrix3d R1 = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(shift.xmat.data() + 9 * i);
    const Eigen::Vector3d s(robot.model()->geom_size + 3 * g);
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1 ? 1 : -1) * s[0], (c & 2 ? 1 : -1) * s[1], (c & 4 ? 1 : -1) * s[2]);
      moved = std::max(moved, ((p1 + R1 * corner) - (p0 + R0 * corner)).norm());
    }
  }
  EXPECT_GE(shift.motion, moved);
  EXPECT_LT(shift.motion, 3 * moved);
  EXPECT_THROW(checker.ObstacleShiftOf({}, {}), Error);
}

// a region measured at home proves free only what is free with the obstacle shifted, once its
// budgets are cut by the shift's motion
TEST(CollisionChecker, FreeStepWithObstacleMotionProvesOnlyFreeStates) {
  TempFile file(UncertainPoleScene());
  const Robot robot = Robot::Load(file.path());
  const CollisionChecker checker(robot);
  DataPtr d = robot.MakeData();
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  int proven = 0;
  for (int k = 0; k < 400; ++k) {
    Eigen::VectorXd q(7), u(7);
    for (int i = 0; i < 7; ++i) {
      q[i] = 0.3 * normal(rng);
      u[i] = 0.2 * normal(rng);
    }
    double z[4];
    for (double& x : z) x = 0.3 * normal(rng);  // shifts of about 1.5 cm and 0.15 rad
    const ObstacleShift shift = checker.ObstacleShiftFor(z);
    const auto region = checker.Clearance(d.get(), q, 0.3);
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(7);
    ASSERT_EQ(checker.FreeStep(region, zero, u, 0, 0), checker.FreeStep(region, zero, u));
    const double tau = std::min(1.0, checker.FreeStep(region, zero, u, 0, shift.motion));
    if (tau <= 0) continue;
    ++proven;
    for (int i = 0; i <= 20; ++i) {
      ASSERT_FALSE(checker.InCollision(d.get(), q + (tau * i / 20) * u, shift)) << "sample " << k;
    }
  }
  EXPECT_GT(proven, 50);
}

}  // namespace
}  // namespace pchekov
