// Shared pieces of the Python module _pchekov (docs/python.md): the handles that keep the C++
// objects' lifetimes right, numpy conversions that name the argument, and the runner that
// releases the GIL during a long call and stops it on Ctrl-C.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <exception>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/context.h"
#include "pchekov/execution_io.h"
#include "pchekov/path.h"
#include "pchekov/plan_io.h"
#include "pchekov/robot.h"

namespace pchekov::python {

namespace py = pybind11;

// A loaded robot, shared by the checkers, planners and calls made with it. `busy` counts the calls
// running on it without the GIL; its noise model may not change while one runs.
struct RobotHandle {
  explicit RobotHandle(Robot r) : robot(std::move(r)) {}
  Robot robot;
  std::atomic<int> busy{0};
};
using RobotPtr = std::shared_ptr<RobotHandle>;

// Marks a robot busy for the lifetime of the guard.
class Busy {
 public:
  explicit Busy(RobotHandle& r) : r_(r) { ++r_.busy; }
  ~Busy() { --r_.busy; }
  Busy(const Busy&) = delete;
  Busy& operator=(const Busy&) = delete;

 private:
  RobotHandle& r_;
};

// A collision checker and the robot it refers to.
struct CheckerHandle {
  explicit CheckerHandle(RobotPtr r, CollisionSettings settings = {})
      : robot(std::move(r)), checker(robot->robot, settings) {}
  RobotPtr robot;
  CollisionChecker checker;
};
using CheckerPtr = std::shared_ptr<CheckerHandle>;

// A plan in its saved form, and the file it was read from or last saved to ("" for neither).
struct PlanHandle {
  PlanFile file;
  std::string path;
  double seconds = 0;  // wall-clock time of the library's planning call (0 when read from a file)
  // how errors name the plan: its file, else "plan"
  std::string source() const { return path.empty() ? "plan" : path; }
};

// A batch of executions in its saved form, and its file ("" for none).
struct ExecutionHandle {
  ExecutionFile file;
  std::string path;
};

// --- numpy: inputs are checked and copied; outputs are fresh read-only float64 (or int/bool)
// arrays. A shape entry of -1 takes any size; `shape_text` names the expected shape in messages,
// e.g. "(T, 7)". Non-numeric values raise TypeError, wrong shapes ValueError, both naming `name`.
py::array_t<double> CheckedArray(py::handle value, const std::string& name,
                                 const std::vector<py::ssize_t>& shape,
                                 const std::string& shape_text);
Eigen::VectorXd ToVector(py::handle value, const std::string& name, int size);  // (size,) or (n,)
std::vector<Eigen::VectorXd> ToRows(py::handle value, const std::string& name, int cols);
std::vector<Eigen::MatrixXd> ToMatrices(py::handle value, const std::string& name, int count,
                                        int rows, int cols);

py::array ReadOnly(py::array a);
py::array ToNumpy(const Eigen::VectorXd& v);
py::array ToNumpy(const std::vector<double>& v);
py::array ToNumpy(const Eigen::MatrixXd& m);
py::array ToNumpy(const std::vector<Eigen::VectorXd>& rows, int cols);  // (rows, cols)
py::array ToNumpy(const std::vector<Eigen::MatrixXd>& ms, int rows, int cols);  // (n, rows, cols)
template <class T, class F>
py::array Column(const std::vector<T>& items, F field) {  // one value of each item
  using V = decltype(field(items[0]));
  py::array_t<V> a(static_cast<py::ssize_t>(items.size()));
  for (size_t i = 0; i < items.size(); ++i) a.mutable_at(i) = field(items[i]);
  return ReadOnly(a);
}

// The trajectory argument of `caller`: a pchekov.Trajectory, or a pchekov.Plan's trajectory;
// checked for `dof` joints (CheckTrajectory). Throws TypeError for anything else.
Trajectory TrajectoryArgument(py::handle value, const std::string& caller, int dof);

// A positive or non-negative count of threads, checked: "threads: must be >= 0, got -1".
int ThreadsArgument(int threads);

// Runs `work()` (which must not touch Python objects) on a worker thread. This thread waits for
// it without the GIL, taking the GIL back every 50 ms to run Python's signal handlers: when one
// raises (Ctrl-C: KeyboardInterrupt), the call's cancellation is requested, the worker is joined
// (a cancelled long call throws pchekov::Stopped at its next check) and the Python exception is
// raised. Otherwise `work`'s result is returned, or its exception rethrown here.
template <class Work>
auto RunInterruptible(const Cancellation& cancel, Work&& work) -> decltype(work()) {
  using Result = decltype(work());
  std::optional<Result> result;
  std::exception_ptr error;
  std::promise<void> done;
  std::future<void> finished = done.get_future();
  std::thread worker([&] {
    try {
      result.emplace(work());
    } catch (...) {
      error = std::current_exception();
    }
    done.set_value();
  });
  bool interrupted = false;
  for (;;) {
    bool ready;
    {
      py::gil_scoped_release release;
      ready = finished.wait_for(std::chrono::milliseconds(50)) == std::future_status::ready;
    }
    if (ready) break;
    if (PyErr_CheckSignals() != 0) {
      interrupted = true;
      cancel.Request();
      break;
    }
  }
  {
    py::gil_scoped_release release;
    worker.join();
  }
  if (interrupted) throw py::error_already_set();
  if (error) std::rethrow_exception(error);
  return std::move(*result);
}

// The parts of the module, one per file.
void RegisterModel(py::module_& m);      // model.cc: NoiseModel, Robot, CollisionChecker, ...
void RegisterPlanning(py::module_& m);   // planning.cc: Trajectory, Planner, Plan, risk
void RegisterExecution(py::module_& m);  // execution.cc: execute, Execution, validate
void RegisterRender(py::module_& m);     // render.cc: render

}  // namespace pchekov::python
