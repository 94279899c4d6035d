// pchekov experiment: the paper's Table I experiment over many cases, resumable, with plots;
// splits the cases across MPI ranks when started by mpirun (built with MPI).
#include <unistd.h>

#include <spdlog/fmt/fmt.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "progress.h"
#include "pchekov/data.h"
#include "pchekov/error.h"
#include "pchekov/experiment.h"
#include "pchekov/queries.h"

#ifdef PCHEKOV_WITH_MPI
// the C API only (OpenMPI's C++ bindings warn under -Wextra)
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace pchekov::cli {
namespace {

struct ExperimentOptions {
  std::string scene = "pole";
  std::string arm;  // empty: the scene's planning arm
  std::string preset = "paper";
  ExperimentSettings settings;
  double noise_scale = 1;
  std::string out;
  std::string cache_dir;  // empty: DefaultCacheDir()
  bool no_plots = false;
  bool no_time_limit = false;
  int threads = 0;  // risk estimation and execution threads per process; 0: all cores
  CLI::Option* cases = nullptr;
  CLI::Option* runs = nullptr;
  CLI::Option* trajectory_samples = nullptr;
  RiskOptions risk;
};

ExperimentSettings Resolve(ExperimentOptions& o) {
  ExperimentSettings s = o.settings;
  if (o.preset == "smoke") {
    if (!o.cases->count()) s.cases = 10;
    if (!o.runs->count()) s.runs = 20;
    if (!o.risk.nodes->count()) s.pchekov.risk.nodes = 2;
    if (!o.risk.samples->count()) s.pchekov.risk.samples = 128;
  }
  if (!(s.pchekov.chance > 0 && s.pchekov.chance < 1)) {
    throw Error(fmt::format("--chance must be in (0, 1), got {:g}", s.pchekov.chance));
  }
  s.scene = ResolveScene(o.scene);
  s.cache_dir = o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir;
  // config.json records 1e9 as the time limit
  s.time_limit = PlanningTimeLimit(o.no_time_limit, s.time_limit, s.pchekov.chekov.trajopt);
  s.arm = o.arm;
  s.noise_scale = o.noise_scale;  // the scene's noise model, scaled (as pchekov plan --noise-scale)
  return s;
}

// the progress bar, or a plain line per case with its rates
class Progress {
 public:
  Progress(int total, int already) : report_("experiment", "cases", total, already), total_(total),
                                     finished_(already) {}

  void Update(const CaseRecord& r) {
    ++finished_;
    std::string rates;
    if (r.status == CaseStatus::kDone) {
      rates = fmt::format(": chekov {:.0f}%, p-chekov {:.0f}%", 100 * r.chekov.continuous.rate,
                          100 * r.pchekov.continuous.rate);
    }
    report_.Update(finished_, fmt::format("experiment: case {} {}{} ({}/{}), {:.0f} s elapsed, "
                                          "ETA {}",
                                          r.index, ToString(r.status), rates, finished_, total_,
                                          report_.elapsed(),
                                          ProgressReport::Duration(report_.Eta(finished_))));
  }

 private:
  ProgressReport report_;
  int total_, finished_;
};

std::string Pct(double v) { return std::isfinite(v) ? fmt::format("{:.1f}%", 100 * v) : "n/a"; }

// summary, plots and the final report; the exit status
int Finish(const ResultsFolder& folder, const Experiment& experiment, bool plots) {
  ExperimentSummary s = Summarize(folder.records(), experiment.settings(),
                                  experiment.paper_scenario(), experiment.robot().title());
  // the plots first, so that the summary lists only those written; a gnuplot failure is
  // reported after the summary is saved
  std::string plot_error;
  if (plots && s.evaluated > 0) {
    try {
      s.plots = WritePlots(folder.dir(), folder.records(), s);
    } catch (const Error& e) {
      plot_error = e.what();
    }
  }
  WriteSummary(folder.dir(), s);
  fmt::print("{}: {} cases, {} filtered (start or goal risk above {:g}), {} errors, {} evaluated\n",
             s.scene_name, s.finished, s.filtered, s.tolerance * s.chance, s.errors, s.evaluated);
  if (!s.table.empty()) {
    fmt::print(
        "  overall collision rate: Chekov {}, p-Chekov {}; p-Chekov satisfies the chance "
        "constraint in {} of cases (continuous), {} (discrete)\n",
        Pct(s.table[2].value), Pct(s.table[3].value), Pct(s.table[6].value),
        Pct(s.table[13].value));
  }
  fmt::print("wrote {}/summary.md and summary.json\n", folder.dir());
  if (plots && s.evaluated == 0) fmt::print("no evaluated case: no plots\n");
  if (!plot_error.empty()) throw Error(plot_error);
  if (!s.plots.empty()) {
    std::string names;
    for (const std::string& name : s.plots) names += (names.empty() ? "" : ", ") + name;
    fmt::print("wrote {}/{}\n", folder.dir(), names);
  }
  return s.errors > 0 ? 6 : 0;
}

int RunSingle(const ExperimentSettings& settings, const Context& context, const std::string& out,
              bool plots) {
  const Experiment experiment(settings);
  ResultsFolder folder = ResultsFolder::Open(
      out, experiment.ConfigJson(), [&] { return experiment.MakeCases(); }, experiment.robot());
  const std::vector<int> pending = folder.Pending();
  fmt::print(stderr, "experiment: {} cases, {} finished before, {} to run\n", folder.cases().size(),
             folder.records().size(), pending.size());
  Progress progress(static_cast<int>(folder.cases().size()),
                    static_cast<int>(folder.records().size()));
  for (int index : pending) {
    const CaseRecord r = experiment.RunCase(index, folder.cases()[index], context);
    folder.Append(r);
    progress.Update(r);
  }
  return Finish(folder, experiment, plots);
}

// set by mpirun (OpenMPI, MPICH / PMI, PMIx)
int LauncherSize() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"}) {
    if (const char* v = std::getenv(name)) return std::atoi(v);
  }
  return 0;
}

#ifdef PCHEKOV_WITH_MPI

constexpr int kTagRecord = 1;
constexpr int kTagDone = 2;

struct MpiSession {
  MpiSession() {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
  }
  ~MpiSession() { MPI_Finalize(); }
  int rank = 0, size = 1;
};

void Broadcast(std::string& text) {
  long n = static_cast<long>(text.size());
  MPI_Bcast(&n, 1, MPI_LONG, 0, MPI_COMM_WORLD);
  text.resize(n);
  MPI_Bcast(text.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
}

std::string JoinInts(const std::vector<int>& v) {
  std::string s;
  for (int i : v) s += fmt::format("{} ", i);
  return s;
}

std::vector<int> SplitInts(const std::string& s) {
  std::vector<int> v;
  const char* p = s.c_str();
  char* end = nullptr;
  for (long x = std::strtol(p, &end, 10); end != p; x = std::strtol(p, &end, 10)) {
    v.push_back(static_cast<int>(x));
    p = end;
  }
  return v;
}

// rank 0 opens the folder and merges; every rank runs the pending cases j with j % size == rank
int RunMpi(const ExperimentSettings& settings, const Context& context, const std::string& out,
           bool plots) {
  MpiSession mpi;
  // a stub MPI_Comm_rank (see cmake/mpi.cmake) would make every process rank 0
  if (const char* env = std::getenv("OMPI_COMM_WORLD_RANK"); env && std::atoi(env) != mpi.rank) {
    throw Error(
        fmt::format("MPI reports rank {} where mpirun started rank {}: the MPI calls reach "
                    "another library's stubs (see cmake/mpi.cmake)",
                    mpi.rank, env));
  }
  // rank 0 first: it builds the roadmap when it is not cached yet, and checks the folder
  std::unique_ptr<Experiment> experiment;
  std::unique_ptr<ResultsFolder> folder;
  std::string error, cases_json, pending_text;
  if (mpi.rank == 0) {
    try {
      experiment = std::make_unique<Experiment>(settings);
      folder = std::make_unique<ResultsFolder>(ResultsFolder::Open(
          out, experiment->ConfigJson(), [&] { return experiment->MakeCases(); },
          experiment->robot()));
      cases_json = QueriesToJson(folder->cases());
      pending_text = JoinInts(folder->Pending());
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  Broadcast(error);
  if (!error.empty()) {
    if (mpi.rank == 0) throw Error(error);
    return 1;
  }
  Broadcast(cases_json);
  Broadcast(pending_text);
  std::vector<Query> cases;
  if (mpi.rank != 0) {
    try {
      experiment = std::make_unique<Experiment>(settings);
      cases = QueriesFromJson(cases_json, experiment->robot(), "the cases of rank 0");
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  int ok = error.empty() ? 1 : 0, all_ok = 0;
  MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (!all_ok) {
    if (!error.empty()) fmt::print(stderr, "pchekov: error: rank {}: {}\n", mpi.rank, error);
    if (mpi.rank == 0) throw Error("a rank could not load the experiment (see its message)");
    return 1;
  }
  const std::vector<int> pending = SplitInts(pending_text);
  const std::vector<Query>& my_cases = mpi.rank == 0 ? folder->cases() : cases;

  try {
    if (mpi.rank != 0) {
      // workers: send each record as it finishes, without waiting for rank 0 to take it
      std::vector<std::unique_ptr<std::string>> buffers;
      std::vector<MPI_Request> requests;
      for (size_t j = mpi.rank; j < pending.size(); j += mpi.size) {
        buffers.push_back(std::make_unique<std::string>(
            CaseRecordToJson(experiment->RunCase(pending[j], my_cases[pending[j]], context))));
        requests.emplace_back();
        MPI_Isend(buffers.back()->data(), static_cast<int>(buffers.back()->size()), MPI_CHAR, 0,
                  kTagRecord, MPI_COMM_WORLD, &requests.back());
      }
      requests.emplace_back();
      MPI_Isend(nullptr, 0, MPI_CHAR, 0, kTagDone, MPI_COMM_WORLD, &requests.back());
      MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
      return 0;
    }

    fmt::print(stderr, "experiment: {} cases, {} finished before, {} to run on {} ranks\n",
               folder->cases().size(), folder->records().size(), pending.size(), mpi.size);
    Progress progress(static_cast<int>(folder->cases().size()),
                      static_cast<int>(folder->records().size()));
    int workers_done = 0;
    // takes one message from a worker (blocking when `wait`); false when none was waiting
    auto receive = [&](bool wait) {
      MPI_Status status;
      if (!wait) {
        int flag = 0;
        MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
        if (!flag) return false;
      } else {
        MPI_Probe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &status);
      }
      int n = 0;
      MPI_Get_count(&status, MPI_CHAR, &n);
      std::string text(n, '\0');
      MPI_Recv(text.data(), n, MPI_CHAR, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD,
               MPI_STATUS_IGNORE);
      if (status.MPI_TAG == kTagDone) {
        ++workers_done;
      } else {
        const CaseRecord r =
            CaseRecordFromJson(text, fmt::format("a record from rank {}", status.MPI_SOURCE));
        folder->Append(r);
        progress.Update(r);
      }
      return true;
    };
    for (size_t j = 0; j < pending.size(); j += mpi.size) {
      while (receive(false)) {
      }
      const CaseRecord r = experiment->RunCase(pending[j], my_cases[pending[j]], context);
      folder->Append(r);
      progress.Update(r);
    }
    while (workers_done < mpi.size - 1) receive(true);
    return Finish(*folder, *experiment, plots);
  } catch (const std::exception& e) {
    // another rank may be waiting on this one: end them all
    fmt::print(stderr, "pchekov: error: rank {}: {}\n", mpi.rank, e.what());
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, 1);
    return 1;
  }
}

#endif  // PCHEKOV_WITH_MPI

int RunExperiment(ExperimentOptions& o) {
  if (o.out.empty()) throw Error("--out: give the results folder");
  EstimateTrajectoryRiskWhenAsked(o.settings.pchekov, *o.trajectory_samples);
  const ExperimentSettings settings = Resolve(o);
  const QuietMujocoWarnings quiet;  // the executor records them per run
  const Context context{o.threads};
#ifdef PCHEKOV_WITH_MPI
  if (LauncherSize() >= 1) return RunMpi(settings, context, o.out, !o.no_plots);
#else
  if (LauncherSize() > 1) {
    throw Error(fmt::format(
        "started by mpirun with {} processes, but this build has no MPI (install libopenmpi-dev "
        "and rebuild); every process would run the whole experiment",
        LauncherSize()));
  }
#endif
  return RunSingle(settings, context, o.out, !o.no_plots);
}

}  // namespace

void AddExperimentCommand(CLI::App& app, Run& run) {
  auto o = std::make_shared<ExperimentOptions>();
#ifdef PCHEKOV_WITH_MPI
  const std::string mpi = "This build has MPI: under `mpirun -np K` the cases are split across "
                          "the K ranks and rank 0 merges them, with the same results.";
#else
  const std::string mpi = "This build has no MPI (install libopenmpi-dev and rebuild to run "
                          "under mpirun).";
#endif
  CLI::App* cmd = app.add_subcommand(
      "experiment",
      "The paper's Table I experiment: --cases start/goal pairs (sampled with --seed, or the "
      "first of --queries), each planned with deterministic Chekov and with p-Chekov and each "
      "plan executed --runs times in full dynamics. Cases whose start or goal risk (from "
      "Chekov's plan) exceeds 150% of --chance are filtered. Writes into --out: config.json, "
      "queries.json, cases.jsonl (one record per finished case, appended as it finishes), "
      "summary.json, summary.md (Table I layout beside the paper's numbers, and the "
      "breakdown) and four PNG plots (gnuplot). Rerunning the same command resumes: finished "
      "cases are not redone; with a larger --cases it grows, keeping them; a folder of another "
      "configuration is refused. Results depend on "
      "the seed and settings, not on --threads or the number of MPI ranks (except where a "
      "planner hits its --time-limit). " + mpi +
      " Exit status: 0 every case finished, 6 every case finished but some recorded an error "
      "(see their message in cases.jsonl), 1 error (bad option, folder of another "
      "configuration, gnuplot failure: see --no-plots), 105 and up command-line syntax.");
  AddSceneOption(*cmd, o->scene, o->arm);
  cmd->add_option("--out", o->out, "results folder (created; resumed when it exists)")->required();
  cmd->add_option("--preset", o->preset,
                  "paper: 500 cases, 100 runs; smoke: 10 cases, 20 runs, --samples 128 --nodes 2 "
                  "(a quick check). Options given explicitly override the preset")
      ->capture_default_str()
      ->check(CLI::IsMember({"paper", "smoke"}));
  o->cases = cmd->add_option("--cases", o->settings.cases, "start/goal cases")
                 ->capture_default_str()
                 ->check(CLI::Range(1, 1000000));
  o->runs = cmd->add_option("--runs", o->settings.runs, "noisy executions per plan")
                ->capture_default_str()
                ->check(CLI::Range(1, 1000000));
  cmd->add_option("--chance", o->settings.pchekov.chance, "chance constraint Delta")
      ->capture_default_str();
  cmd->add_option("--seed", o->settings.seed,
                  "case sampling seed; each case's execution seeds derive from it and the case "
                  "index")
      ->capture_default_str();
  cmd->add_option("--queries", o->settings.queries_file,
                  "take the cases from this file (pchekov queries --out) instead of sampling");
  o->risk = AddRiskOptions(*cmd, o->settings.pchekov.risk);
  cmd->add_option("--max-iterations", o->settings.pchekov.max_iterations,
                  "p-Chekov iterations (the paper used 50)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--d-step", o->settings.pchekov.d_step,
                  "hit-in distance increase per violation (m)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  AddScreenOptions(*cmd, o->settings.pchekov);
  AddLoopOptions(*cmd, o->settings.pchekov);
  o->trajectory_samples = AddRiskMeasureOptions(*cmd, o->settings.pchekov);
  AddNominalObstaclesOption(*cmd, o->settings.nominal_obstacles);
  AddSubproblemSolverOption(*cmd, o->settings.pchekov.chekov.trajopt);
  AddControlPeriodOption(*cmd, o->settings.pchekov.lqg);
  cmd->add_option("--waypoints", o->settings.pchekov.chekov.trajopt.waypoints,
                  "TrajOpt waypoints T")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000));
  cmd->add_option("--time-limit", o->settings.time_limit,
                  "planning time limit of each planner on each case (s)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-time-limit", o->no_time_limit,
                "no wall-clock limit in planning (TrajOpt's included), so that results do not "
                "depend on the machine's speed (the sanitizer builds' tests use it)")
      ->excludes("--time-limit");
  cmd->add_option("--noise-scale", o->noise_scale,
                  "multiplies every std of the default noise model (docs/algorithms.md)")
      ->capture_default_str()
      ->check(PositiveFinite());
  cmd->add_option("--roadmap-nodes", o->settings.roadmap.nodes, "roadmap milestones")
      ->capture_default_str()
      ->check(CLI::Range(10, 1000000));
  cmd->add_option("--cache-dir", o->cache_dir,
                  "roadmap cache folder (default: $PCHEKOV_CACHE_DIR, else "
                  "$XDG_CACHE_HOME/pchekov or ~/.cache/pchekov)");
  cmd->add_option("--threads", o->threads,
                  "risk estimation and execution threads per process (0: all cores)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-plots", o->no_plots, "skip the PNG plots (no gnuplot needed)");
  cmd->callback([&run, o] { run = [o] { return RunExperiment(*o); }; });
}

}  // namespace pchekov::cli
