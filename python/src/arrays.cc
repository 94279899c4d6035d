// numpy conversions of the Python module: checked inputs, read-only outputs.
#include <spdlog/fmt/fmt.h>

#include <sstream>

#include "common.h"
#include "pchekov/error.h"

namespace pchekov::python {

namespace {

std::string ShapeText(const py::array& a) {
  std::ostringstream s;
  s << '(';
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
  s << (a.ndim() == 1 ? ",)" : ")");
  return s.str();
}

}  // namespace

py::array_t<double> CheckedArray(py::handle value, const std::string& name,
                                 const std::vector<py::ssize_t>& shape,
                                 const std::string& shape_text) {
  const std::string expected = name + ": expected a float64 array of shape " + shape_text;
  py::array a = py::array::ensure(value);  // lists and tuples too; null when numpy cannot
  if (!a) throw py::type_error(expected + ", got " + std::string(py::str(py::type::of(value))));
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') {
    throw py::type_error(expected + ", got dtype " + std::string(py::str(a.dtype())));
  }
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || a.shape(i) == shape[i];
  if (!ok) throw py::value_error(expected + ", got shape " + ShapeText(a));
  return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
}

Eigen::VectorXd ToVector(py::handle value, const std::string& name, int size) {
  const auto a =
      CheckedArray(value, name, {size}, size < 0 ? "(n,)" : fmt::format("({},)", size));
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
}

std::vector<Eigen::VectorXd> ToRows(py::handle value, const std::string& name, int cols) {
  const auto a = CheckedArray(value, name, {-1, cols}, fmt::format("(T, {})", cols));
  std::vector<Eigen::VectorXd> rows(a.shape(0));
  for (size_t t = 0; t < rows.size(); ++t) {
    rows[t] = Eigen::Map<const Eigen::VectorXd>(a.data(t, 0), cols);
  }
  return rows;
}

std::vector<Eigen::MatrixXd> ToMatrices(py::handle value, const std::string& name, int count,
                                        int rows, int cols) {
  const auto a = CheckedArray(value, name, {count, rows, cols},
                              fmt::format("({}, {}, {})", count, rows, cols));
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::vector<Eigen::MatrixXd> ms(count);
  for (int t = 0; t < count; ++t) ms[t] = Eigen::Map<const RowMajor>(a.data(t, 0, 0), rows, cols);
  return ms;
}

py::array ReadOnly(py::array a) {
  a.attr("flags").attr("writeable") = false;
  return a;
}

py::array ToNumpy(const Eigen::VectorXd& v) {
  py::array_t<double> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return ReadOnly(a);
}

py::array ToNumpy(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return ReadOnly(a);
}

py::array ToNumpy(const Eigen::MatrixXd& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) a.mutable_at(i, j) = m(i, j);
  }
  return ReadOnly(a);
}

py::array ToNumpy(const std::vector<Eigen::VectorXd>& rows, int cols) {
  py::array_t<double> a({static_cast<py::ssize_t>(rows.size()), static_cast<py::ssize_t>(cols)});
  for (size_t t = 0; t < rows.size(); ++t) {
    if (rows[t].size() != cols) throw Error("internal: a row of the wrong size");
    std::copy(rows[t].data(), rows[t].data() + cols, a.mutable_data(t, 0));
  }
  return ReadOnly(a);
}

py::array ToNumpy(const std::vector<Eigen::MatrixXd>& ms, int rows, int cols) {
  py::array_t<double> a({static_cast<py::ssize_t>(ms.size()), static_cast<py::ssize_t>(rows),
                         static_cast<py::ssize_t>(cols)});
  for (size_t t = 0; t < ms.size(); ++t) {
    if (ms[t].rows() != rows || ms[t].cols() != cols) {
      throw Error("internal: a matrix of the wrong size");
    }
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) a.mutable_at(t, i, j) = ms[t](i, j);
    }
  }
  return ReadOnly(a);
}

Trajectory TrajectoryArgument(py::handle value, const std::string& caller, int dof) {
  Trajectory trajectory;
  if (py::isinstance<PlanHandle>(value)) {
    trajectory = value.cast<const PlanHandle&>().file.trajectory;
  } else if (py::isinstance<Trajectory>(value)) {
    trajectory = value.cast<const Trajectory&>();
  } else {
    throw py::type_error(caller + ": trajectory: expected a pchekov.Trajectory or a pchekov.Plan, "
                         "got " + std::string(py::str(py::type::of(value))));
  }
  CheckTrajectory(trajectory, dof, caller);
  return trajectory;
}

int ThreadsArgument(int threads) {
  if (threads < 0) throw Error(fmt::format("threads: must be >= 0 (0: all cores), got {}", threads));
  return threads;
}

}  // namespace pchekov::python
