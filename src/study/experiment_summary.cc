// The experiment's summary: the layout of the paper's Table I, the statistical breakdown, and
// their JSON and Markdown forms.
#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "custom_entries.h"
#include "pchekov/error.h"
#include "pchekov/experiment.h"
#include "pchekov/io.h"

namespace pchekov {
namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Table I of the paper (Dai et al., ICRA 2019), 10% chance constraint, in row order:
// tabletop with a pole, tabletop with a container
struct PaperRow {
  const char* group;
  const char* subject;
  const char* measure;
  double pole, container;
  bool percent;
};
constexpr PaperRow kPaper[] = {
    {"Planning Time (s)", "deterministic Chekov", "average", 1.10, 1.27, false},
    {"Planning Time (s)", "p-Chekov", "average", 19.34, 31.17, false},
    {"Overall Collision Rate", "deterministic Chekov", "average", 0.2751, 0.4104, true},
    {"Overall Collision Rate", "p-Chekov", "average", 0.1139, 0.1646, true},
    {"Average Path Length (rad)", "deterministic Chekov", "average", 0.51, 0.60, false},
    {"Average Path Length (rad)", "p-Chekov", "average", 0.68, 0.84, false},
    {"P-Chekov Performance", "continuous chance constraint satisfaction rate", "", 0.8760, 0.8220, true},
    {"P-Chekov Performance", "continuous satisfied cases", "average planning time (s)", 15.40, 22.95, false},
    {"P-Chekov Performance", "continuous satisfied cases", "average collision rate", 0.0008, 0.0011, true},
    {"P-Chekov Performance", "continuous satisfied cases", "average risk reduction", 0.25, 0.33, false},
    {"P-Chekov Performance", "continuous violated cases", "average planning time (s)", 46.22, 67.12, false},
    {"P-Chekov Performance", "continuous violated cases", "average collision rate", 0.8850, 0.8802, true},
    {"P-Chekov Performance", "continuous violated cases", "average risk reduction", -0.44, -0.13, false},
    {"P-Chekov Performance", "discrete chance constraint satisfaction rate", "", 0.9440, 0.8680, true},
    {"P-Chekov Performance", "discrete satisfied cases", "average planning time (s)", 18.76, 25.15, false},
    {"P-Chekov Performance", "discrete satisfied cases", "average collision rate", 0.0013, 0.0010, true},
    {"P-Chekov Performance", "discrete satisfied cases", "average risk reduction", 0.19, 0.28, false},
    {"P-Chekov Performance", "discrete violated cases", "average planning time (s)", 28.08, 68.78, false},
    {"P-Chekov Performance", "discrete violated cases", "average collision rate", 0.7339, 0.8659, true},
    {"P-Chekov Performance", "discrete violated cases", "average risk reduction", -0.39, -0.23, false},
};
// the paper's breakdown (Sec. V, container only): 17.00% by the deterministic solution,
// 82.20% satisfied in all, 4.60% edge collisions, the rest failed otherwise
constexpr double kPaperBreakdownContainer[4] = {0.17, 0.652, 0.046, 0.132};

struct Stat {
  double sum = 0;
  int n = 0;
  void Add(double v) { sum += v, ++n; }
  double Mean() const { return n ? sum / n : kNaN; }
};

double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Format(double v, bool percent) {
  if (!std::isfinite(v)) return "n/a";
  return percent ? fmt::format("{:.2f}%", 100 * v) : fmt::format("{:.2f}", v);
}

// the executed plans of both planners by estimate, in the risk mode's measured rate
std::vector<CalibrationBin> Calibrate(const std::vector<const CaseRecord*>& done,
                                      bool discrete) {
  constexpr int kEdges = sizeof(kCalibrationEdges) / sizeof(kCalibrationEdges[0]);
  std::vector<CalibrationBin> bins;
  for (int k = 0; k < 2; ++k) {
    for (int b = 0; b <= kEdges; ++b) {
      CalibrationBin bin;
      bin.planner = kPlannerNames[k];
      bin.low = b == 0 ? 0 : kCalibrationEdges[b - 1];
      bin.high = b < kEdges ? kCalibrationEdges[b] : std::numeric_limits<double>::infinity();
      Stat estimate, rate;
      for (const CaseRecord* r : done) {
        const PlannerOutcome& o = OutcomeOf(*r, k);
        const double e = o.estimated_risk;
        const bool in = b == 0 ? e == 0 : e > bin.low && e <= bin.high;
        if (!o.executed || !in) continue;
        const CollisionRate& measured = discrete ? o.discrete : o.continuous;
        estimate.Add(e);
        rate.Add(measured.rate);
        bin.above += measured.lower > e;
      }
      bin.plans = estimate.n;
      bin.mean_estimate = estimate.Mean();
      bin.mean_rate = rate.Mean();
      bins.push_back(bin);
    }
  }
  return bins;
}

// per planner, the plans with a whole-motion risk; none when no plan has one
std::vector<MotionRiskCheck> CheckMotionRisks(const std::vector<const CaseRecord*>& done) {
  std::vector<MotionRiskCheck> checks;
  for (int k = 0; k < 2; ++k) {
    MotionRiskCheck c;
    c.planner = kPlannerNames[k];
    Stat estimate, rate;
    for (const CaseRecord* r : done) {
      const PlannerOutcome& o = OutcomeOf(*r, k);
      const MotionRisk& m = o.motion_risk;
      if (!o.executed || m.samples == 0) continue;
      estimate.Add(m.estimate);
      rate.Add(o.continuous.rate);
      c.overlapping += m.lower <= o.continuous.upper && o.continuous.lower <= m.upper;
      c.union_below += o.estimated_risk < m.estimate;
      c.union_below_interval += o.estimated_risk < m.lower;
    }
    c.plans = estimate.n;
    c.mean_estimate = estimate.Mean();
    c.mean_rate = rate.Mean();
    checks.push_back(c);
  }
  if (checks[0].plans + checks[1].plans == 0) checks.clear();
  return checks;
}

std::string BinLabel(const CalibrationBin& b) {
  if (b.high == 0) return "0";
  if (std::isinf(b.high)) return fmt::format("> {:g}", b.low);
  return fmt::format("({:g}, {:g}]", b.low, b.high);
}

}  // namespace

PaperScenario PaperScenarioOf(const Robot& robot) {
  const auto text = internal::CustomText(robot.model(), "pchekov:paper_scenario");
  if (!text) return PaperScenario::kNone;
  if (*text == "pole") return PaperScenario::kPole;
  if (*text == "container") return PaperScenario::kContainer;
  throw Error("scene '" + robot.scene_path() + "', pchekov:paper_scenario: \"" + *text +
              "\" is not one of the paper's scenarios (pole, container)");
}

ExperimentSummary Summarize(const std::vector<CaseRecord>& records,
                            const ExperimentSettings& settings, PaperScenario scenario,
                            const std::string& scene_name) {
  ExperimentSummary s;
  s.scene = settings.scene;
  s.scene_name = scene_name;
  s.chance = settings.pchekov.chance;
  s.tolerance = settings.tolerance;
  s.runs = settings.runs;
  s.cases = settings.cases;
  s.risk_mode = ToString(settings.pchekov.risk.mode);
  s.initial_hit_in = settings.pchekov.initial_hit_in;
  std::vector<const CaseRecord*> done;
  for (const CaseRecord& r : records) {
    ++s.finished;
    if (r.status == CaseStatus::kFiltered) ++s.filtered;
    if (r.status == CaseStatus::kError) ++s.errors;
    if (r.status == CaseStatus::kDone) done.push_back(&r);
  }
  s.evaluated = static_cast<int>(done.size());

  // the rows, in the paper's order
  Stat time[2], rate[2], length[2];
  std::vector<double> times[2];
  // [continuous, discrete][satisfied, violated]
  Stat group_time[2][2], group_rate[2][2], group_reduction[2][2];
  int satisfied[2] = {0, 0};
  int chekov_satisfied = 0;
  Stat p_length, c_length;
  int breakdown[4] = {0, 0, 0, 0};
  for (const CaseRecord* r : done) {
    const PlannerOutcome* o[2] = {&r->chekov, &r->pchekov};
    for (int k = 0; k < 2; ++k) {
      if (o[k]->ran) {
        time[k].Add(o[k]->planning_seconds);
        times[k].push_back(o[k]->planning_seconds);
      }
      if (o[k]->executed) {
        rate[k].Add(o[k]->continuous.rate);
        length[k].Add(o[k]->path_length);
      }
    }
    if (r->chekov.executed && r->chekov.satisfies_continuous) ++chekov_satisfied;
    if (r->chekov.executed && r->pchekov.executed) {
      c_length.Add(r->chekov.path_length);
      p_length.Add(r->pchekov.path_length);
    }
    const PlannerOutcome& p = r->pchekov;
    for (int d = 0; d < 2; ++d) {
      const bool sat = p.executed && (d == 0 ? p.satisfies_continuous : p.satisfies_discrete);
      satisfied[d] += sat;
      const int g = sat ? 0 : 1;
      group_time[d][g].Add(p.planning_seconds);
      if (p.executed) {
        const double pr = d == 0 ? p.continuous.rate : p.discrete.rate;
        group_rate[d][g].Add(pr);
        if (r->chekov.executed) {
          group_reduction[d][g].Add((d == 0 ? r->chekov.continuous.rate : r->chekov.discrete.rate) -
                                    pr);
        }
      }
    }
    const bool cont = p.executed && p.satisfies_continuous;
    if (cont && p.iterations <= 1) ++breakdown[0];
    else if (cont) ++breakdown[1];
    else if (p.executed && p.satisfies_discrete) ++breakdown[2];
    else ++breakdown[3];
    if (!p.executed) ++s.pchekov_no_plan;
    if (p.status == "time limit" || p.message.find("time limit") != std::string::npos) {
      ++s.pchekov_time_limit;
    }
  }
  const int n = s.evaluated;
  auto frac = [n](int k) { return n ? static_cast<double>(k) / n : kNaN; };
  std::vector<std::pair<double, int>> values = {
      {time[0].Mean(), time[0].n}, {time[1].Mean(), time[1].n},
      {rate[0].Mean(), rate[0].n}, {rate[1].Mean(), rate[1].n},
      {length[0].Mean(), length[0].n}, {length[1].Mean(), length[1].n}};
  for (int d = 0; d < 2; ++d) {
    values.push_back({frac(satisfied[d]), n});
    for (int g = 0; g < 2; ++g) {
      values.push_back({group_time[d][g].Mean(), group_time[d][g].n});
      values.push_back({group_rate[d][g].Mean(), group_rate[d][g].n});
      values.push_back({group_reduction[d][g].Mean(), group_reduction[d][g].n});
    }
  }
  for (size_t i = 0; i < values.size(); ++i) {
    const PaperRow& p = kPaper[i];
    TableRow row;
    row.group = p.group;
    row.subject = p.subject;
    row.measure = p.measure;
    row.value = values[i].first;
    row.n = values[i].second;
    row.paper = scenario == PaperScenario::kPole        ? p.pole
                : scenario == PaperScenario::kContainer ? p.container
                                                        : kNaN;
    row.percent = p.percent;
    s.table.push_back(row);
  }
  s.satisfied_deterministic = frac(breakdown[0]);
  s.satisfied_iterations = frac(breakdown[1]);
  s.failed_edge = frac(breakdown[2]);
  s.failed_other = frac(breakdown[3]);
  for (int b = 0; b < 4; ++b) {
    s.paper_breakdown[b] = scenario == PaperScenario::kContainer ? kPaperBreakdownContainer[b] : kNaN;
  }
  s.median_planning_chekov = Median(times[0]);
  s.median_planning_pchekov = Median(times[1]);
  s.chekov_satisfaction = frac(chekov_satisfied);
  s.satisfied_mean_rate_over_chance = group_rate[0][0].Mean() / s.chance;
  s.path_length_ratio = c_length.n && c_length.sum > 0 ? p_length.sum / c_length.sum : kNaN;
  s.calibration = Calibrate(done, s.risk_mode == ToString(RiskMode::kDiscrete));
  s.motion_risk = CheckMotionRisks(done);
  return s;
}

std::string SummaryToJson(const ExperimentSummary& s) {
  json rows = json::array();
  for (const TableRow& r : s.table) {
    rows.push_back({{"group", r.group},
                    {"subject", r.subject},
                    {"measure", r.measure},
                    {"value", Number(r.value)},
                    {"paper", Number(r.paper)},
                    {"n", r.n},
                    {"unit", r.percent ? "fraction" : ""}});
  }
  const char* names[4] = {"satisfied_by_deterministic_solution", "satisfied_after_iterations",
                          "failed_edge_collisions", "failed_otherwise"};
  const double ours[4] = {s.satisfied_deterministic, s.satisfied_iterations, s.failed_edge,
                          s.failed_other};
  json breakdown = json::object(), paper = json::object();
  for (int b = 0; b < 4; ++b) {
    breakdown[names[b]] = Number(ours[b]);
    paper[names[b]] = Number(s.paper_breakdown[b]);
  }
  json calibration = json::array();
  for (const CalibrationBin& b : s.calibration) {
    calibration.push_back({{"planner", b.planner},
                           {"low", b.low},
                           {"high", Number(b.high)},
                           {"plans", b.plans},
                           {"mean_estimate", Number(b.mean_estimate)},
                           {"mean_rate", Number(b.mean_rate)},
                           {"measured_interval_above_estimate", b.above}});
  }
  json motion = json::array();
  for (const MotionRiskCheck& c : s.motion_risk) {
    motion.push_back({{"planner", c.planner},
                      {"plans", c.plans},
                      {"intervals_overlapping", c.overlapping},
                      {"union_sum_below_estimate", c.union_below},
                      {"union_sum_below_interval", c.union_below_interval},
                      {"mean_estimate", Number(c.mean_estimate)},
                      {"mean_rate", Number(c.mean_rate)}});
  }
  json j = {
      {"scene", s.scene},
      {"scene_name", s.scene_name},
      {"chance", s.chance},
      {"tolerance", s.tolerance},
      {"risk_mode", s.risk_mode},
      {"initial_hit_in", s.initial_hit_in},
      {"runs", s.runs},
      {"cases", {{"configured", s.cases}, {"finished", s.finished}, {"filtered", s.filtered},
                 {"errors", s.errors}, {"evaluated", s.evaluated}}},
      {"table", rows},
      {"breakdown", breakdown},
      {"paper_breakdown", paper},
      {"further",
       {{"median_planning_seconds_chekov", Number(s.median_planning_chekov)},
        {"median_planning_seconds_pchekov", Number(s.median_planning_pchekov)},
        {"chekov_continuous_satisfaction_rate", Number(s.chekov_satisfaction)},
        {"satisfied_mean_collision_rate_over_chance", Number(s.satisfied_mean_rate_over_chance)},
        {"path_length_ratio_pchekov_over_chekov", Number(s.path_length_ratio)},
        {"pchekov_no_plan", s.pchekov_no_plan},
        {"pchekov_time_limit", s.pchekov_time_limit}}},
      {"calibration", calibration},
      {"plots", s.plots}};
  if (!motion.empty()) j["motion_risk"] = motion;
  return j.dump(2) + "\n";
}

std::string SummaryToMarkdown(const ExperimentSummary& s) {
  const bool paper = std::isfinite(s.table.empty() ? kNaN : s.table[0].paper);
  std::string md = "# p-Chekov experiment: " + s.scene_name + "\n\n";
  md += fmt::format(
      "Scene `{}`; chance constraint {:g}; {} noisy executions per plan; a plan satisfies the "
      "chance constraint when its collision rate is at most {:g}% of it ({:g}).\n\n"
      "Cases: {} configured, {} finished, {} filtered (start or goal risk above {:g}), {} errors, "
      "**{} evaluated** (the table below). p-Chekov's risk mode: {}.\n\n",
      s.scene, s.chance, s.runs, 100 * s.tolerance, s.tolerance * s.chance, s.cases, s.finished,
      s.filtered, s.tolerance * s.chance, s.errors, s.evaluated, s.risk_mode);
  md += "## Table I layout\n\n";
  md += std::string("| | | | this run | n | ") + (paper ? "paper |\n" : "paper (no such scene) |\n");
  md += "|---|---|---|---:|---:|---:|\n";
  std::string last_group, last_subject;
  for (const TableRow& r : s.table) {
    const std::string group = r.group == last_group ? "" : r.group;
    const std::string subject = r.subject == last_subject && r.group == last_group ? "" : r.subject;
    last_group = r.group;
    last_subject = r.subject;
    md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", group, subject, r.measure,
                      Format(r.value, r.percent), r.n, Format(r.paper, r.percent));
  }
  md += "\nCollision rates are continuous-time (any contact at any physics step) except in the "
        "discrete rows (contacts at waypoints). Risk reduction: Chekov's collision rate minus "
        "p-Chekov's on the same case. Path length: joint-space length of the nominal waypoints. "
        "Averages of collision rate, path length and risk reduction are over cases with an "
        "executed plan.\n\n";
  md += "## Breakdown (p-Chekov, continuous time)\n\n";
  // the paper gives its breakdown for the container scene only
  md += std::isfinite(s.paper_breakdown[0]) ? "| | this run | paper (container) |\n|---|---:|---:|\n"
                                            : "| | this run | paper (none for this scene) |\n|---|---:|---:|\n";
  const char* labels[4] = {"satisfied by the deterministic solution", "satisfied after iterations",
                           "failed with edge collisions", "failed otherwise"};
  const double ours[4] = {s.satisfied_deterministic, s.satisfied_iterations, s.failed_edge,
                          s.failed_other};
  for (int b = 0; b < 4; ++b) {
    md += std::string("| ") + labels[b] + " | " + Format(ours[b], true) + " | " +
          Format(s.paper_breakdown[b], true) + " |\n";
  }
  if (s.initial_hit_in > 0) {
    md += fmt::format(
        "\nSatisfied by the deterministic solution: p-Chekov's first plan passed its risk test. "
        "That plan is Chekov's with an initial hit-in distance of {:g} m at every waypoint "
        "(Chekov's own only where that found no plan), not the paper's deterministic solution.",
        s.initial_hit_in);
  } else {
    md += "\nSatisfied by the deterministic solution: p-Chekov's first plan passed its risk "
          "test, so it is deterministic Chekov's.";
  }
  md += " Edge collisions: the continuous-time rate violates the constraint while the waypoint "
        "rate satisfies it.\n\n";
  md += "## Further figures\n\n";
  md += fmt::format(
      "- median planning time: Chekov {} s, p-Chekov {} s\n"
      "- deterministic Chekov's own continuous satisfaction rate: {}\n"
      "- p-Chekov's continuous-satisfied cases: mean collision rate {} of the chance constraint\n"
      "- path length, p-Chekov / Chekov (cases where both executed): {}\n"
      "- p-Chekov without a trajectory: {}; p-Chekov stopped by a time limit: {}\n",
      Format(s.median_planning_chekov, false), Format(s.median_planning_pchekov, false),
      Format(s.chekov_satisfaction, true), Format(s.satisfied_mean_rate_over_chance, true),
      Format(s.path_length_ratio, false), s.pchekov_no_plan, s.pchekov_time_limit);
  md += fmt::format(
      "\n## Calibration ({} risk)\n\n"
      "Executed plans by their estimated total risk, against their measured collision rates "
      "({} runs each; high: plans whose rate's 95% interval lies wholly above their estimate). "
      "An estimate above 1 is a union sum, not a probability.\n\n"
      "| planner | estimate | plans | mean estimate | mean measured rate | high |\n"
      "|---|---|---:|---:|---:|---:|\n",
      s.risk_mode, s.runs);
  for (const CalibrationBin& b : s.calibration) {
    if (b.plans == 0) continue;
    md += fmt::format("| {} | {} | {} | {:.4f} | {:.4f} | {} |\n", b.planner, BinLabel(b), b.plans,
                      b.mean_estimate, b.mean_rate, b.above);
  }
  if (!s.motion_risk.empty()) {
    md += fmt::format(
        "\n## Whole-motion risk\n\n"
        "Executed plans with a whole-motion risk estimate, against their measured continuous-time "
        "rates ({} runs each; overlapping: the estimate's interval and the rate's 95% interval "
        "overlap; union below: the union sum is below the whole-motion estimate, or below its "
        "interval).\n\n"
        "| planner | plans | overlapping | union below estimate | union below interval | "
        "mean estimate | mean measured rate |\n"
        "|---|---:|---:|---:|---:|---:|---:|\n",
        s.runs);
    for (const MotionRiskCheck& c : s.motion_risk) {
      md += fmt::format("| {} | {} | {} | {} | {} | {:.4f} | {:.4f} |\n", c.planner, c.plans,
                        c.overlapping, c.union_below, c.union_below_interval, c.mean_estimate,
                        c.mean_rate);
    }
  }
  if (!s.plots.empty()) {
    md += "\nPlots:";
    for (size_t i = 0; i < s.plots.size(); ++i) md += (i ? ", " : " ") + s.plots[i];
    md += ".\n";
  }
  return md;
}

void WriteSummary(const std::string& dir, const ExperimentSummary& summary) {
  WriteFileAtomic(dir + "/summary.json", SummaryToJson(summary));
  WriteFileAtomic(dir + "/summary.md", SummaryToMarkdown(summary));
}

}  // namespace pchekov
