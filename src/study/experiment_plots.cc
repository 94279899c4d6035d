// The experiment's plots, drawn by gnuplot (pngcairo) from data files in a temporary folder.
#include <fcntl.h>
#include <spdlog/fmt/fmt.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "pchekov/error.h"
#include "pchekov/experiment.h"
#include "subprocess.h"

namespace pchekov {
namespace {

const char* kColors[2] = {"#d62728", "#1f77b4"};

// a temporary folder inside `dir`, removed with everything in it at destruction
class TempDir {
 public:
  explicit TempDir(const std::string& dir) {
    std::string pattern = dir + "/.plots.XXXXXX";
    if (!::mkdtemp(pattern.data())) {
      throw Error("WritePlots: cannot make a temporary folder in '" + dir + "': " +
                  std::strerror(errno));
    }
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

void Write(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out.flush()) throw Error("WritePlots: cannot write '" + path + "'");
}

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// runs gnuplot on `script` in `folder`; throws with its last message line unless it exits with 0
void RunGnuplot(const std::string& folder, const std::string& script) {
  const std::string cwd = std::filesystem::absolute(folder).string();
  std::unique_ptr<internal::Subprocess> gnuplot;
  try {
    gnuplot = std::make_unique<internal::Subprocess>(std::vector<std::string>{"gnuplot", script},
                                                     -1, cwd + "/gnuplot.log", cwd);
  } catch (const Error& e) {
    throw Error("WritePlots: " + std::string(e.what()) +
                "; install the Debian package gnuplot-nox, or pass --no-plots");
  }
  const std::string failure = gnuplot->Wait();
  if (failure.empty()) return;
  if (gnuplot->exit_status() == 127) {
    throw Error("WritePlots: gnuplot not found; install the Debian package gnuplot-nox, or pass "
                "--no-plots");
  }
  const std::string last = gnuplot->LastLogLine();
  throw Error("WritePlots: gnuplot " + failure + (last.empty() ? "" : ": " + last));
}

}  // namespace

std::vector<std::string> WritePlots(const std::string& dir, const std::vector<CaseRecord>& records,
                                    const ExperimentSummary& summary) {
  std::vector<const CaseRecord*> done;
  for (const CaseRecord& r : records) {
    if (r.status == CaseStatus::kDone) done.push_back(&r);
  }
  if (done.empty()) throw Error("WritePlots: no evaluated case to plot");
  const TempDir tmp(dir);
  const std::string& t = tmp.path();
  std::ostringstream gp;
  auto terminal = [&](int width) {
    gp << "set terminal pngcairo size " << width << ",560 font 'sans,11'\n";
  };
  terminal(900);
  gp << "set encoding utf8\n";
  std::vector<std::string> outputs;
  auto begin_plot = [&](const std::string& name) {
    gp << "reset\nset output '" << name << "'\nset grid\n";
    outputs.push_back(name);
  };
  const std::string pc = summary.risk_mode == "discrete" ? "discrete" : "continuous";

  // planning time: empirical distribution functions on a log axis
  {
    std::string series;
    for (int k = 0; k < 2; ++k) {
      std::vector<double> v;
      for (const CaseRecord* r : done) {
        const PlannerOutcome& o = OutcomeOf(*r, k);
        if (o.ran) v.push_back(std::max(o.planning_seconds, 1e-4));
      }
      if (v.empty()) continue;
      std::sort(v.begin(), v.end());
      std::string data;
      for (size_t i = 0; i < v.size(); ++i) {
        data += fmt::format("{:g} {:g}\n", v[i], static_cast<double>(i + 1) / v.size());
      }
      const std::string file = fmt::format("planning_{}.dat", k);
      Write(t + "/" + file, data);
      series += std::string(series.empty() ? "" : ", ") + "'" + file +
                "' using 1:2 with steps lw 2 lc rgb '" + kColors[k] + "' title " +
                Quote(kPlannerNames[k]);
    }
    begin_plot("planning_time.png");
    gp << "set logscale x\nset xlabel 'planning time (s)'\nset ylabel 'fraction of cases'\n"
       << "set yrange [0:1.02]\nset key bottom right\n"
       << "set title "
       << Quote(fmt::format("Planning time distribution, {} ({} cases)", summary.scene_name,
                            done.size()))
       << "\nplot " << series << "\n";
  }

  // continuous-time collision rates: histogram of the cases, the satisfaction limit marked
  {
    const int bins = 20;
    std::vector<int> counts[2] = {std::vector<int>(bins, 0), std::vector<int>(bins, 0)};
    int n[2] = {0, 0};
    for (const CaseRecord* r : done) {
      const PlannerOutcome* o[2] = {&r->chekov, &r->pchekov};
      for (int k = 0; k < 2; ++k) {
        if (!o[k]->executed) continue;
        ++counts[k][std::clamp(static_cast<int>(o[k]->continuous.rate * bins), 0, bins - 1)];
        ++n[k];
      }
    }
    std::string data;
    for (int b = 0; b < bins; ++b) {
      data += fmt::format("{:g}", (b + 0.5) / bins);
      for (int k = 0; k < 2; ++k) {
        data += fmt::format(" {:g}", n[k] ? double(counts[k][b]) / n[k] : 0.0);
      }
      data += "\n";
    }
    Write(t + "/rates.dat", data);
    const double w = 1.0 / bins, limit = summary.tolerance * summary.chance;
    begin_plot("collision_rates.png");
    gp << "set xlabel 'continuous-time collision rate of the case (" << summary.runs
       << " runs)'\nset ylabel 'fraction of cases'\nset xrange [0:1]\nset yrange [0:*]\n"
       << "set style fill solid 0.6 border -1\nset key top right\n"
       << fmt::format(
              "set arrow from {0:g}, graph 0 to {0:g}, graph 1 nohead dt 2 lw 2 lc 'black'\n",
              limit)
       << fmt::format("set label {} at {:g}, graph 0.95\n",
                      Quote(fmt::format("{:g}% of chance", 100 * summary.tolerance)), limit + 0.01)
       << "set title " << Quote("Collision rates per case, " + summary.scene_name) << "\n"
       << fmt::format(
              "plot 'rates.dat' using ($1-{0:g}):2:({1:g}) with boxes lc rgb '{2}' title {3}, "
              "'rates.dat' using ($1+{0:g}):3:({1:g}) with boxes lc rgb '{4}' title {5}\n",
              w / 4, w / 2, kColors[0], Quote(kPlannerNames[0]), kColors[1], Quote(kPlannerNames[1]));
  }

  // calibration: estimated total risk against the measured rate of the same mode, one panel
  // per planner, each on its own axes (Chekov's union sums reach far past p-Chekov's risks)
  {
    terminal(1300);
    begin_plot("calibration.png");
    gp << "set multiplot layout 1,2 title "
       << Quote("Predicted vs measured risk, " + summary.scene_name) << "\n";
    for (int k = 0; k < 2; ++k) {
      std::string data;
      double right = 0.02, top = 0.02;
      for (const CaseRecord* r : done) {
        const PlannerOutcome& o = OutcomeOf(*r, k);
        if (!o.executed) continue;
        const double measured = pc == "discrete" ? o.discrete.rate : o.continuous.rate;
        data += fmt::format("{:g} {:g}\n", o.estimated_risk, measured);
        right = std::max(right, o.estimated_risk);
        top = std::max(top, measured);
      }
      const std::string file = fmt::format("calibration_{}.dat", k);
      Write(t + "/" + file, data.empty() ? "0 0\n" : data);
      const double range = 1.05 * std::max(right, top);
      gp << "set xlabel 'estimated " << pc << " risk'\nset ylabel 'measured " << pc
         << " collision rate (" << summary.runs << " runs)'\n"
         << fmt::format("set xrange [0:{0:g}]\nset yrange [0:{1:g}]\nset key top left\n", range,
                        std::min(range, 1.0))
         << "set title " << Quote(kPlannerNames[k]) << "\n"
         << "plot x with lines dt 2 lc 'black' title 'measured = estimated', '" << file
         << "' using 1:2 with points pt 7 ps 0.8 lc rgb '" << kColors[k] << "' "
         << (data.empty() ? "notitle" : "title 'plans'") << "\n";
    }
    gp << "unset multiplot\nset output\n";
    terminal(900);
  }

  // the breakdown of p-Chekov's cases
  {
    const char* labels[4] = {"satisfied: deterministic", "satisfied: iterations",
                             "failed: edge collisions", "failed: otherwise"};
    const double ours[4] = {summary.satisfied_deterministic, summary.satisfied_iterations,
                            summary.failed_edge, summary.failed_other};
    const bool paper = std::isfinite(summary.paper_breakdown[0]);
    std::string data;
    for (int b = 0; b < 4; ++b) {
      data += fmt::format("{} {:g}", Quote(labels[b]), 100 * ours[b]);
      if (paper) data += fmt::format(" {:g}", 100 * summary.paper_breakdown[b]);
      data += "\n";
    }
    Write(t + "/breakdown.dat", data);
    begin_plot("breakdown.png");
    gp << "set style data histograms\nset style histogram clustered gap 1\n"
       << "set style fill solid 0.7 border -1\nset boxwidth 0.9\nset ylabel 'cases (%)'\n"
       << "set yrange [0:100]\nset key top right\n"
       << "set title "
       << Quote(fmt::format("p-Chekov breakdown (continuous time), {}, {} cases",
                            summary.scene_name, done.size()))
       << "\nplot 'breakdown.dat' using 2:xtic(1) lc rgb '#1f77b4' title 'this run'"
       << (paper ? ", '' using 3 lc rgb '#999999' title 'paper'" : "") << "\n";
  }

  Write(t + "/plots.gp", gp.str());
  RunGnuplot(t, "plots.gp");
  for (const std::string& name : outputs) {
    std::error_code ec;
    std::filesystem::rename(t + "/" + name, dir + "/" + name, ec);
    if (ec) throw Error("WritePlots: cannot write '" + dir + "/" + name + "': " + ec.message());
  }
  return outputs;
}

}  // namespace pchekov
