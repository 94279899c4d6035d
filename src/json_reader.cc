#include "json_reader.h"

#include <spdlog/fmt/fmt.h>

#include <cmath>

namespace pchekov {
namespace internal {

Json ParseJson(const std::string& text, const std::string& source) {
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    throw Error(source + ": not valid JSON (" + e.what() + ")");
  }
}

void JsonReader::Fail(const std::string& field, const std::string& what) const {
  throw Error(source_ + ": field '" + field + "' " + what);
}

const Json& JsonReader::Field(const Json& object, const std::string& name,
                              const std::string& where) const {
  if (!object.is_object() || !object.contains(name)) {
    throw Error(source_ + ": missing field '" + where + name + "'");
  }
  return object.at(name);
}

double JsonReader::Number(const Json& object, const std::string& name,
                          const std::string& where) const {
  const Json& v = Field(object, name, where);
  if (!v.is_number()) Fail(where + name, "is not a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(where + name, "is not finite");
  return x;
}

int JsonReader::Integer(const Json& object, const std::string& name,
                        const std::string& where) const {
  const double x = Number(object, name, where);
  if (x != std::floor(x) || std::abs(x) > 2e9) Fail(where + name, "is not an integer");
  return static_cast<int>(x);
}

std::uint64_t JsonReader::Unsigned(const Json& object, const std::string& name,
                                   const std::string& where) const {
  const Json& v = Field(object, name, where);
  if (v.is_number_unsigned()) return v.get<std::uint64_t>();
  if (v.is_number_integer() && v.get<std::int64_t>() >= 0) return v.get<std::uint64_t>();
  Fail(where + name, "is not a non-negative integer");
}

bool JsonReader::Bool(const Json& object, const std::string& name,
                      const std::string& where) const {
  const Json& v = Field(object, name, where);
  if (!v.is_boolean()) Fail(where + name, "is not a boolean");
  return v.get<bool>();
}

std::string JsonReader::String(const Json& object, const std::string& name,
                               const std::string& where) const {
  const Json& v = Field(object, name, where);
  if (!v.is_string()) Fail(where + name, "is not a string");
  return v.get<std::string>();
}

const Json& JsonReader::Array(const Json& object, const std::string& name,
                              const std::string& where) const {
  const Json& v = Field(object, name, where);
  if (!v.is_array()) Fail(where + name, "is not an array");
  return v;
}

std::vector<std::string> JsonReader::Strings(const Json& object, const std::string& name,
                                             const std::string& where) const {
  std::vector<std::string> out;
  for (const Json& s : Array(object, name, where)) {
    if (!s.is_string()) Fail(where + name, "must hold strings");
    out.push_back(s.get<std::string>());
  }
  return out;
}

Eigen::VectorXd JsonReader::Vector(const Json& object, const std::string& name, int size,
                                   const std::string& where) const {
  return VectorValue(Field(object, name, where), size, where + name);
}

std::vector<double> JsonReader::Numbers(const Json& object, const std::string& name,
                                        const std::string& where) const {
  const Eigen::VectorXd v = Vector(object, name, -1, where);
  return std::vector<double>(v.data(), v.data() + v.size());
}

Eigen::VectorXd JsonReader::VectorValue(const Json& v, int size, const std::string& field) const {
  if (!v.is_array() || (size >= 0 && static_cast<int>(v.size()) != size)) {
    Fail(field, size >= 0 ? fmt::format("must be an array of {} numbers", size)
                          : "must be an array of numbers");
  }
  Eigen::VectorXd out(v.size());
  for (int i = 0; i < static_cast<int>(v.size()); ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
      Fail(fmt::format("{}[{}]", field, i), "is not a finite number");
    }
    out[i] = v[i].get<double>();
  }
  return out;
}

Eigen::MatrixXd JsonReader::MatrixValue(const Json& v, int rows, int cols,
                                        const std::string& field) const {
  if (!v.is_array() || static_cast<int>(v.size()) != rows) {
    Fail(field, fmt::format("must be a {} x {} matrix (an array of rows)", rows, cols));
  }
  Eigen::MatrixXd out(rows, cols);
  for (int i = 0; i < rows; ++i) {
    out.row(i) = VectorValue(v[i], cols, fmt::format("{}[{}]", field, i)).transpose();
  }
  return out;
}

std::vector<Eigen::MatrixXd> JsonReader::Matrices(const Json& object, const std::string& name,
                                                  int count, int rows, int cols) const {
  const Json& v = Field(object, name, "");
  if (!v.is_array() || static_cast<int>(v.size()) != count) {
    Fail(name, fmt::format("must hold {} matrices", count));
  }
  std::vector<Eigen::MatrixXd> out;
  for (int k = 0; k < count; ++k) {
    out.push_back(MatrixValue(v[k], rows, cols, fmt::format("{}[{}]", name, k)));
  }
  return out;
}

}  // namespace internal
}  // namespace pchekov
