// pchekov summary: plans and their executions side by side, as a table (or JSON).
#include <spdlog/fmt/fmt.h>

#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "pchekov/error.h"
#include "pchekov/io.h"
#include "pchekov/execution_io.h"
#include "pchekov/plan_io.h"

namespace pchekov::cli {
namespace {

struct SummaryOptions {
  std::vector<std::string> plans;
  std::vector<std::string> executions;
  bool json = false;
};

std::string Rate(const CollisionRate& r) {
  return fmt::format("{:>5.1f}% [{:>4.1f}, {:>4.1f}]", 100 * r.rate, 100 * r.lower, 100 * r.upper);
}

int RunSummary(const SummaryOptions& o) {
  if (o.plans.size() != o.executions.size()) {
    throw Error(fmt::format("summary: give one --exec per --plan ({} plans, {} executions)",
                            o.plans.size(), o.executions.size()));
  }
  nlohmann::json rows = nlohmann::json::array();
  fmt::print("{:<10} {:>9} {:>10} {:>8} {:<26} {:<26} {}\n", "planner", "plan (s)", "est. risk",
             "chance", "continuous collisions", "discrete collisions", "satisfied (<= 1.5 chance)");
  for (size_t k = 0; k < o.plans.size(); ++k) {
    const PlanFile plan = PlanFromJson(ReadFile(o.plans[k]), o.plans[k]);
    const ExecutionFile exec = ExecutionFromJson(ReadFile(o.executions[k]), o.executions[k]);
    if (exec.model_hash != plan.model_hash) {
      throw Error("summary: " + o.executions[k] + " was run in another scene than " + o.plans[k]);
    }
    const double planning = plan.iterations.empty() || plan.planner == "chekov"
                                ? plan.timings.total
                                : [&] {
                                    double s = 0;
                                    for (const auto& it : plan.iterations) {
                                      s += it.planning_seconds + it.risk_seconds;
                                    }
                                    return s;
                                  }();
    fmt::print("{:<10} {:>9.3f} {:>10.4f} {:>8.3f} {:<26} {:<26} {}\n", plan.planner, planning,
               plan.total_risk, exec.chance, Rate(exec.continuous_collision_rate),
               Rate(exec.discrete_collision_rate), exec.satisfies_continuous ? "yes" : "no");
    rows.push_back({{"plan", o.plans[k]},
                    {"planner", plan.planner},
                    {"planning_seconds", planning},
                    {"estimated_risk", plan.total_risk},
                    {"risk_mode", ToString(plan.risk_settings.mode)},
                    {"chance", exec.chance},
                    {"runs", exec.continuous_collision_rate.runs},
                    {"continuous_collision_rate", exec.continuous_collision_rate.rate},
                    {"discrete_collision_rate", exec.discrete_collision_rate.rate},
                    {"satisfies_continuous", exec.satisfies_continuous},
                    {"satisfies_discrete", exec.satisfies_discrete}});
  }
  fmt::print(
      "(collision rates: measured in {} noisy executions each in full MuJoCo dynamics, with "
      "Clopper-Pearson 95% intervals)\n",
      o.plans.empty() ? 0 : rows[0]["runs"].get<int>());
  if (o.json) fmt::print("{}\n", rows.dump(1));
  return 0;
}

}  // namespace

void AddSummaryCommand(CLI::App& app, Run& run) {
  auto o = std::make_shared<SummaryOptions>();
  CLI::App* cmd = app.add_subcommand(
      "summary", "Print plans and their executions side by side: planning time, estimated risk, "
                 "measured continuous and discrete collision rates");
  cmd->add_option("--plan", o->plans, "a plan JSON (repeat, in the order of --exec)")->required();
  cmd->add_option("--exec", o->executions, "its execution JSON from `pchekov execute`")->required();
  cmd->add_flag("--json", o->json, "also print the table as JSON");
  cmd->callback([&run, o] { run = [o] { return RunSummary(*o); }; });
}

}  // namespace pchekov::cli
