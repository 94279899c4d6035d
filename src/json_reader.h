// Private: the one reader of JSON fields for the library's files (plans, executions, queries,
// experiment records). Every error names the source and the field:
// "plan.json: field 'timings.total' is not a number".
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pchekov/error.h"

namespace pchekov {
namespace internal {

using Json = nlohmann::json;

// Parses `text`; throws pchekov::Error "SOURCE: not valid JSON (...)".
Json ParseJson(const std::string& text, const std::string& source);

// v as a std::vector, the form nlohmann::json writes as an array of numbers.
inline std::vector<double> ToStdVector(const Eigen::VectorXd& v) {
  return {v.data(), v.data() + v.size()};
}

// Typed access to the fields of JSON objects. `where` is the path of the object in the file,
// ending with a dot ("timings.", "runs[3]."), prefixed to the field's name in messages.
class JsonReader {
 public:
  explicit JsonReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& field, const std::string& what) const;

  const Json& Field(const Json& object, const std::string& name, const std::string& where = "") const;
  double Number(const Json& object, const std::string& name, const std::string& where = "") const;
  int Integer(const Json& object, const std::string& name, const std::string& where = "") const;
  std::uint64_t Unsigned(const Json& object, const std::string& name,
                         const std::string& where = "") const;
  bool Bool(const Json& object, const std::string& name, const std::string& where = "") const;
  std::string String(const Json& object, const std::string& name,
                     const std::string& where = "") const;
  const Json& Array(const Json& object, const std::string& name, const std::string& where = "") const;
  std::vector<std::string> Strings(const Json& object, const std::string& name,
                                   const std::string& where = "") const;
  // finite numbers; size < 0: any count
  Eigen::VectorXd Vector(const Json& object, const std::string& name, int size = -1,
                         const std::string& where = "") const;
  std::vector<double> Numbers(const Json& object, const std::string& name,
                              const std::string& where = "") const;
  // the value `v` itself, named `field` in messages
  Eigen::VectorXd VectorValue(const Json& v, int size, const std::string& field) const;
  // rows x cols, as an array of rows
  Eigen::MatrixXd MatrixValue(const Json& v, int rows, int cols, const std::string& field) const;
  std::vector<Eigen::MatrixXd> Matrices(const Json& object, const std::string& name, int count,
                                        int rows, int cols) const;

  // One of the names `parse` accepts (`names` lists them for the message; parse throws
  // pchekov::Error for the others).
  template <typename Parse>
  auto Choice(const Json& object, const std::string& name, const std::string& where, Parse parse,
              const std::string& names) const {
    const std::string value = String(object, name, where);
    try {
      return parse(value);
    } catch (const Error&) {  // its message has no source and may quote a line break
      Fail(where + name, "is " + Json(value).dump() + ", not " + names);
    }
  }

 private:
  std::string source_;
};

}  // namespace internal
}  // namespace pchekov
