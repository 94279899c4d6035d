#include "ompl_roadmap.h"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/planners/prm/ConnectionStrategy.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/prm/SPARS.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/Exception.h>
#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <random>

#include "parallel.h"
#include "pchekov/error.h"

namespace pchekov {
namespace internal {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// ompl's console output goes to spdlog; its info lines are debug detail for us
class SpdlogOutputHandler : public ompl::msg::OutputHandler {
 public:
  void log(const std::string& text, ompl::msg::LogLevel level, const char*, int) override {
    switch (level) {
      case ompl::msg::LOG_WARN:
        spdlog::warn("ompl: {}", text);
        break;
      case ompl::msg::LOG_ERROR:
        spdlog::error("ompl: {}", text);
        break;
      case ompl::msg::LOG_INFO:
      case ompl::msg::LOG_DEBUG:
        spdlog::debug("ompl: {}", text);
        break;
      default:
        spdlog::trace("ompl: {}", text);
        break;
    }
  }
};

void RouteOmplLogging() {
  static std::once_flag once;
  // leaked on purpose: ompl may log during static destruction
  std::call_once(once, [] { ompl::msg::useOutputHandler(new SpdlogOutputHandler); });
}

Eigen::VectorXd ToEigen(const ob::State* state, int dof) {
  const double* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
  return Eigen::Map<const Eigen::VectorXd>(values, dof);
}

void FromEigen(const Eigen::VectorXd& q, ob::State* state) {
  double* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
  for (int i = 0; i < q.size(); ++i) values[i] = q[i];
}

// one random stream shared by every sampler a planner allocates, so the draw sequence depends
// only on the seed and the (single-threaded) order of calls; never ompl's global RNG
struct SampleStream {
  explicit SampleStream(unsigned seed) : seed(seed), rng(seed) {}
  // back to the first draw: ompl's setup() samples a few states for its own checks, and the
  // milestones should not depend on how many
  void Restart() {
    rng.seed(seed);
    draws = 0;
  }
  // uniform in [0, 1) from the top 53 bits: the same on every platform
  double Uniform01() { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
  unsigned seed;
  std::mt19937_64 rng;
  long draws = 0;
};

class SeededSampler : public ob::StateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::shared_ptr<SampleStream> stream)
      : ob::StateSampler(space),
        bounds_(space->as<ob::RealVectorStateSpace>()->getBounds()),
        stream_(std::move(stream)) {}

  void sampleUniform(ob::State* state) override {
    ++stream_->draws;
    double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    for (size_t i = 0; i < bounds_.low.size(); ++i) {
      v[i] = bounds_.low[i] + stream_->Uniform01() * (bounds_.high[i] - bounds_.low[i]);
    }
  }

  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    ++stream_->draws;
    double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    const double* c = near->as<ob::RealVectorStateSpace::StateType>()->values;
    for (size_t i = 0; i < bounds_.low.size(); ++i) {
      const double lo = std::max(bounds_.low[i], c[i] - distance);
      const double hi = std::min(bounds_.high[i], c[i] + distance);
      v[i] = lo + stream_->Uniform01() * (hi - lo);
    }
  }

  void sampleGaussian(ob::State* state, const ob::State* mean, double stddev) override {
    ++stream_->draws;
    double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    const double* c = mean->as<ob::RealVectorStateSpace::StateType>()->values;
    for (size_t i = 0; i < bounds_.low.size(); ++i) {
      // box-muller; 1 - u keeps the log argument in (0, 1]
      const double u1 = 1.0 - stream_->Uniform01(), u2 = stream_->Uniform01();
      const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
      v[i] = std::clamp(c[i] + stddev * z, bounds_.low[i], bounds_.high[i]);
    }
  }

 private:
  ob::RealVectorBounds bounds_;
  std::shared_ptr<SampleStream> stream_;
};

class ArmValidityChecker : public ob::StateValidityChecker {
 public:
  ArmValidityChecker(const ob::SpaceInformationPtr& si, const CollisionChecker& checker)
      : ob::StateValidityChecker(si), checker_(checker), dof_(checker.robot().dof()) {}

  bool isValid(const ob::State* state) const override {
    return !checker_.InCollision(ToEigen(state, dof_));
  }

 private:
  const CollisionChecker& checker_;
  int dof_;
};

// the planners here call it from one thread (the counters are not atomic)
class ArmMotionValidator : public ob::MotionValidator {
 public:
  ArmMotionValidator(const ob::SpaceInformationPtr& si, const CollisionChecker& checker,
                     double resolution)
      : ob::MotionValidator(si),
        checker_(checker),
        dof_(checker.robot().dof()),
        resolution_(resolution) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    ++checks_;
    const bool ok = checker_.CheckEdge(ToEigen(s1, dof_), ToEigen(s2, dof_), resolution_).valid;
    ok ? ++valid_ : ++invalid_;
    return ok;
  }

  // states in order from s1, so that the last valid one is known
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    ++checks_;
    const Eigen::VectorXd q1 = ToEigen(s1, dof_), q2 = ToEigen(s2, dof_);
    const int segments = checker_.EdgeStates(q1, q2, resolution_) - 1;
    for (int k = 0; k <= segments; ++k) {
      const double s = static_cast<double>(k) / segments;
      if (checker_.InCollision(q1 + s * (q2 - q1))) {
        last_valid.second = std::max(0, k - 1) / static_cast<double>(segments);
        if (last_valid.first) FromEigen(q1 + last_valid.second * (q2 - q1), last_valid.first);
        ++invalid_;
        return false;
      }
    }
    ++valid_;
    return true;
  }

  long checks() const { return checks_; }

 private:
  const CollisionChecker& checker_;
  int dof_;
  double resolution_;
  mutable long checks_ = 0;
};

// the joint-limit box with our sampler, validity checker and edge check
struct OmplSetup {
  ob::SpaceInformationPtr si;
  ob::ProblemDefinitionPtr pdef;
  std::shared_ptr<SampleStream> stream;
  std::shared_ptr<ArmMotionValidator> motion;
};

OmplSetup MakeSetup(const CollisionChecker& checker, const RoadmapSettings& settings) {
  const Robot& robot = checker.robot();
  auto space = std::make_shared<ob::RealVectorStateSpace>(robot.dof());
  ob::RealVectorBounds bounds(robot.dof());
  for (int i = 0; i < robot.dof(); ++i) {
    if (!(robot.lower_limits()[i] < robot.upper_limits()[i])) {
      throw Error(fmt::format("Roadmap::Build: joint {} has an empty range [{:g}, {:g}] rad",
                              robot.joint_names()[i], robot.lower_limits()[i],
                              robot.upper_limits()[i]));
    }
    bounds.setLow(i, robot.lower_limits()[i]);
    bounds.setHigh(i, robot.upper_limits()[i]);
  }
  space->setBounds(bounds);
  OmplSetup setup;
  setup.stream = std::make_shared<SampleStream>(settings.seed);
  auto stream = setup.stream;
  space->setStateSamplerAllocator([stream](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(s, stream);
  });
  setup.si = std::make_shared<ob::SpaceInformation>(space);
  setup.si->setStateValidityChecker(std::make_shared<ArmValidityChecker>(setup.si, checker));
  setup.motion = std::make_shared<ArmMotionValidator>(setup.si, checker, settings.edge_resolution);
  setup.si->setMotionValidator(setup.motion);
  setup.si->setup();
  setup.pdef = std::make_shared<ob::ProblemDefinition>(setup.si);
  return setup;
}

// subclasses only to read the planners' graphs in vertex order (getPlannerData drops
// isolated vertices and renumbers)
class PrmGrower : public og::PRM {
 public:
  PrmGrower(const ob::SpaceInformationPtr& si, const ob::ProblemDefinitionPtr& pdef, unsigned k)
      : og::PRM(si) {
    setProblemDefinition(pdef);
    setup();
    // exact, deterministic k nearest (ompl's default GNAT picks pivots with its own RNG)
    nn_ = std::make_shared<ompl::NearestNeighborsLinear<Vertex>>();
    nn_->setDistanceFunction([this](Vertex a, Vertex b) { return distanceFunction(a, b); });
    setConnectionStrategy(og::KStrategy<Vertex>(k, nn_));
  }

  void Extract(int dof, RoadmapGraph* out) const {
    for (Vertex v : boost::make_iterator_range(boost::vertices(g_))) {
      out->milestones.push_back(ToEigen(stateProperty_[v], dof));
    }
    for (const Edge& e : boost::make_iterator_range(boost::edges(g_))) {
      out->edges.emplace_back(static_cast<int>(boost::source(e, g_)),
                              static_cast<int>(boost::target(e, g_)));
    }
  }
};

class LazyPrmGrower : public og::LazyPRM {
 public:
  LazyPrmGrower(const ob::SpaceInformationPtr& si, const ob::ProblemDefinitionPtr& pdef, unsigned k)
      : og::LazyPRM(si) {
    setProblemDefinition(pdef);
    setup();
    nn_ = std::make_shared<ompl::NearestNeighborsLinear<Vertex>>();
    nn_->setDistanceFunction([this](Vertex a, Vertex b) { return distanceFunction(a, b); });
    // plain k nearest, no range bound, like PRM
    setConnectionStrategy(og::KStrategy<Vertex>(k, nn_));
  }
  // the milestones' states (cloned in Grow) are not freed by OMPL 1.5.2's ~LazyPRM (LeakSanitizer,
  // RoadmapTest.PrmAndLazyPrmGiveTheSameGraph); freeMemory() frees them and empties the graph
  ~LazyPrmGrower() override { freeMemory(); }

  // valid milestones with edges to their k nearest, none of the edges checked yet
  void Grow(const ob::PlannerTerminationCondition& ptc) {
    ob::ValidStateSamplerPtr sampler = si_->allocValidStateSampler();
    ob::State* work = si_->allocState();
    while (!ptc) {
      if (sampler->sample(work)) addMilestone(si_->cloneState(work));
    }
    si_->freeState(work);
  }

  // milestones and the unchecked candidate edges; vertices are never removed here (nothing was
  // checked lazily), so indices are the sampling order
  void Extract(int dof, RoadmapGraph* out) const {
    // the graph stores vertices in a list: number them in iteration (= insertion) order
    std::map<Vertex, int> index;
    for (Vertex v : boost::make_iterator_range(boost::vertices(g_))) {
      index.emplace(v, static_cast<int>(out->milestones.size()));
      out->milestones.push_back(ToEigen(stateProperty_[v], dof));
    }
    for (const Edge& e : boost::make_iterator_range(boost::edges(g_))) {
      out->edges.emplace_back(index.at(boost::source(e, g_)), index.at(boost::target(e, g_)));
    }
  }
};

// keeps the edges that pass CheckEdge; the edges are independent, so checking them on several
// threads gives the same result as checking them in order
void KeepValidEdges(const CollisionChecker& checker, double resolution, int threads,
                    RoadmapGraph* graph) {
  const std::vector<std::pair<int, int>>& edges = graph->edges;
  const int count = static_cast<int>(edges.size());
  std::vector<char> valid(count, 0);
  threads = std::max(1, std::min(threads, count / 16));
  graph->threads = threads;
  internal::ParallelFor(
      count, threads, 1, [] { return 0; },
      [&](int&, long i) {
        const auto [a, b] = edges[i];
        valid[i] = checker.CheckEdge(graph->milestones[a], graph->milestones[b], resolution).valid;
      });
  std::vector<std::pair<int, int>> kept;
  for (int i = 0; i < count; ++i) {
    if (valid[i]) kept.push_back(edges[i]);
  }
  graph->edge_checks += count;
  graph->edges = std::move(kept);
}

class SparsGrower : public og::SPARS {
 public:
  SparsGrower(const ob::SpaceInformationPtr& si, const ob::ProblemDefinitionPtr& pdef)
      : og::SPARS(si) {
    setProblemDefinition(pdef);
    setup();
    nn_ = std::make_shared<ompl::NearestNeighborsLinear<DenseVertex>>();
    nn_->setDistanceFunction(
        [this](DenseVertex a, DenseVertex b) { return distanceFunction(a, b); });
    snn_ = std::make_shared<ompl::NearestNeighborsLinear<SparseVertex>>();
    snn_->setDistanceFunction(
        [this](SparseVertex a, SparseVertex b) { return sparseDistanceFunction(a, b); });
    // spars' default k* strategy, on the linear structure
    connectionStrategy_ = og::KStarStrategy<DenseVertex>([this] { return milestoneCount(); }, nn_,
                                                         si_->getStateDimension());
  }
};

void ExtractSpars(const og::SPARS& spars, int dof, RoadmapGraph* out) {
  const og::SPARS::SpannerGraph& s = spars.getRoadmap();
  std::vector<int> index(boost::num_vertices(s), -1);
  for (auto v : boost::make_iterator_range(boost::vertices(s))) {
    const ob::State* state = boost::get(og::SPARS::vertex_state_t(), s, v);
    if (!state) continue;  // spars keeps a null query vertex
    index[v] = static_cast<int>(out->milestones.size());
    out->milestones.push_back(ToEigen(state, dof));
  }
  for (const auto& e : boost::make_iterator_range(boost::edges(s))) {
    const int a = index[boost::source(e, s)], b = index[boost::target(e, s)];
    if (a >= 0 && b >= 0) out->edges.emplace_back(a, b);
  }
}

}  // namespace

const char* PlannerName(RoadmapPlanner planner) {
  switch (planner) {
    case RoadmapPlanner::kPrm:
      return "PRM";
    case RoadmapPlanner::kLazyPrm:
      return "LazyPRM";
    case RoadmapPlanner::kSpars:
      return "SPARS";
  }
  return "?";
}

RoadmapGraph GrowRoadmap(const CollisionChecker& checker, const RoadmapSettings& settings,
                         RoadmapPlanner planner, int threads, double time_limit) {
  RouteOmplLogging();
  const int dof = checker.robot().dof();
  const size_t nodes = static_cast<size_t>(settings.nodes);
  // deterministic give-up: on average fewer than one free sample in 1000
  const long max_draws = 1000L * std::max(settings.nodes, 100);
  RoadmapGraph graph;
  try {
    OmplSetup setup = MakeSetup(checker, settings);
    SampleStream& stream = *setup.stream;
    const auto start = Clock::now();
    auto out_of_samples = [&] { return stream.draws >= max_draws; };
    switch (planner) {
      case RoadmapPlanner::kPrm: {
        PrmGrower prm(setup.si, setup.pdef, static_cast<unsigned>(settings.neighbors));
        stream.Restart();
        prm.growRoadmap(ob::PlannerTerminationCondition(
            [&] { return prm.milestoneCount() >= nodes || out_of_samples(); }));
        graph.grow_seconds = SecondsSince(start);
        prm.Extract(dof, &graph);
        break;
      }
      case RoadmapPlanner::kLazyPrm: {
        LazyPrmGrower lazy(setup.si, setup.pdef, static_cast<unsigned>(settings.neighbors));
        stream.Restart();
        lazy.Grow(ob::PlannerTerminationCondition(
            [&] { return lazy.milestoneCount() >= nodes || out_of_samples(); }));
        lazy.Extract(dof, &graph);
        graph.grow_seconds = SecondsSince(start);
        const auto validate_start = Clock::now();
        KeepValidEdges(checker, settings.edge_resolution, threads, &graph);
        graph.validate_seconds = SecondsSince(validate_start);
        break;
      }
      case RoadmapPlanner::kSpars: {
        SparsGrower spars(setup.si, setup.pdef);
        stream.Restart();
        const auto deadline = start + std::chrono::duration<double>(time_limit);
        spars.constructRoadmap(ob::PlannerTerminationCondition([&] {
                                 return boost::num_vertices(spars.getRoadmap()) > nodes ||
                                        out_of_samples() || Clock::now() > deadline;
                               }),
                               true);
        graph.grow_seconds = SecondsSince(start);
        ExtractSpars(spars, dof, &graph);
        break;
      }
    }
    graph.samples = stream.draws;
    graph.edge_checks += setup.motion->checks();
  } catch (const ompl::Exception& e) {
    throw Error(std::string("Roadmap::Build: OMPL ") + PlannerName(planner) + ": " + e.what());
  }
  if (planner != RoadmapPlanner::kSpars && graph.milestones.size() < nodes) {
    throw Error(fmt::format(
        "Roadmap::Build: found only {} of {} collision-free configurations in {} samples; the "
        "scene leaves the arm almost no free space",
        graph.milestones.size(), settings.nodes, graph.samples));
  }
  return graph;
}

namespace {

// rrtconnect with its own generator seeded, for the same reason as the samplers above
class SeededRrtConnect : public og::RRTConnect {
 public:
  SeededRrtConnect(const ob::SpaceInformationPtr& si, unsigned seed) : og::RRTConnect(si) {
    rng_.setLocalSeed(seed);
  }
};

// the simplifier picks its shortcuts with its own generator
class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, unsigned seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

}  // namespace

RrtConnectRun RunRrtConnect(const CollisionChecker& checker, const Eigen::VectorXd& start,
                            const Eigen::VectorXd& goal, double time_limit, double range,
                            double edge_resolution, bool simplify, unsigned seed) {
  RouteOmplLogging();
  const int dof = checker.robot().dof();
  RrtConnectRun run;
  try {
    RoadmapSettings settings;
    settings.seed = seed;
    settings.edge_resolution = edge_resolution;
    OmplSetup setup = MakeSetup(checker, settings);
    ob::State* start_state = setup.si->allocState();
    ob::State* goal_state = setup.si->allocState();
    FromEigen(start, start_state);
    FromEigen(goal, goal_state);
    setup.pdef->setStartAndGoalStates(start_state, goal_state);
    setup.si->freeState(start_state);
    setup.si->freeState(goal_state);

    const auto t0 = Clock::now();
    SeededRrtConnect rrt(setup.si, seed);
    if (range > 0) rrt.setRange(range);
    rrt.setProblemDefinition(setup.pdef);
    // exact nearest neighbours: ompl's default GNAT picks pivots with its own RNG
    rrt.setNearestNeighbors<ompl::NearestNeighborsLinear>();
    setup.stream->Restart();
    const ob::PlannerStatus status = rrt.solve(ob::timedPlannerTerminationCondition(time_limit));
    run.plan_seconds = SecondsSince(t0);
    if (status != ob::PlannerStatus::EXACT_SOLUTION || !setup.pdef->hasExactSolution()) {
      run.message = fmt::format("RRTConnect: {} after {:g} s", status.asString(), run.plan_seconds);
      return run;
    }
    og::PathGeometric path(*setup.pdef->getSolutionPath()->as<og::PathGeometric>());
    const size_t raw_states = path.getStateCount();
    if (simplify) {
      const auto t1 = Clock::now();
      SeededSimplifier simplifier(setup.si, seed);
      simplifier.simplify(path, ob::timedPlannerTerminationCondition(
                                    std::max(0.0, time_limit - run.plan_seconds)));
      run.simplify_seconds = SecondsSince(t1);
    }
    for (size_t i = 0; i < path.getStateCount(); ++i) {
      run.path.push_back(ToEigen(path.getState(i), dof));
    }
    run.solved = true;
    run.message = fmt::format("RRTConnect: {} states", raw_states);
    if (simplify) run.message += fmt::format(", simplified to {}", run.path.size());
  } catch (const ompl::Exception& e) {
    throw Error(std::string("PlanRrtConnect: OMPL RRTConnect: ") + e.what());
  }
  return run;
}

}  // namespace internal
}  // namespace pchekov
