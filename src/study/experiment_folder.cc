// The experiment's results folder: its configuration, its cases and the records of finished cases.
#include <fcntl.h>
#include <spdlog/fmt/fmt.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <map>
#include <set>
#include <sstream>

#include "json_reader.h"
#include "pchekov/error.h"
#include "pchekov/experiment.h"
#include "pchekov/io.h"

namespace pchekov {
namespace {

using nlohmann::json;

constexpr const char* kConfig = "config.json";
constexpr const char* kQueries = "queries.json";
constexpr const char* kRecords = "cases.jsonl";

bool Exists(const std::string& path) { return std::filesystem::exists(path); }

// leaves of a JSON object as "a.b" paths -> values
void Flatten(const json& j, const std::string& prefix, std::map<std::string, json>* out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      Flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
    }
  } else {
    (*out)[prefix] = j;
  }
}

std::string Short(const json& v) {
  std::string s = v.dump();
  return s.size() > 40 ? s.substr(0, 37) + "..." : s;
}

// throws naming the fields of `wanted` that differ from `found` (the scene path is informative;
// the case count is checked by the caller, since a folder may grow); returns found's case count
int CheckConfig(const std::string& dir, const std::string& found_text,
                const std::string& wanted_text) {
  const std::string path = dir + "/" + kConfig;
  const json found = internal::ParseJson(found_text, path);
  if (!found.is_object() || !found.contains("cases") || !found.at("cases").is_number_integer()) {
    throw Error(path + ": has no integer \"cases\"; not a results folder of this program");
  }
  std::map<std::string, json> a, b;
  Flatten(found, "", &a);
  Flatten(json::parse(wanted_text), "", &b);
  std::vector<std::string> diffs;
  for (const auto& [key, value] : b) {
    if (key == "scene" || key == "cases") continue;
    auto it = a.find(key);
    if (it == a.end()) {
      diffs.push_back(key + " missing there");
    } else if (it->second != value) {
      diffs.push_back(key + " " + Short(it->second) + " there, " + Short(value) + " now");
    }
  }
  for (const auto& [key, value] : a) {
    if (!b.count(key)) diffs.push_back(key + " " + Short(value) + " there, absent now");
  }
  if (diffs.empty()) return found.at("cases").get<int>();
  std::string list;
  for (size_t i = 0; i < diffs.size() && i < 4; ++i) list += (i ? "; " : "") + diffs[i];
  if (diffs.size() > 4) list += fmt::format("; and {} more", diffs.size() - 4);
  throw Error(dir + ": holds results of another configuration (" + list +
              "); use another --out folder or delete this one");
}

void MakeDirs(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    throw Error("cannot make the results folder '" + dir + "': " +
                (ec ? ec.message() : std::string("not a folder")));
  }
}

bool SameQuery(const Query& a, const Query& b) { return a.start == b.start && a.goal == b.goal; }

// a folder of `configured` cases asked for more: the cases it holds must be the first of the
// new ones (sampled cases are prefix-stable, a queries file's are its first ones); then the
// new cases, and after them the new configuration, replace the old (queries.json first, so
// that an interruption in between leaves a folder the next run grows again)
std::vector<Query> Grow(const std::string& dir, const std::vector<Query>& held, int configured,
                        const std::string& config_json,
                        const std::function<std::vector<Query>()>& make_cases,
                        const Robot& robot) {
  const std::string queries_path = dir + "/" + kQueries;
  // through JSON, as the folder will hold them
  std::vector<Query> all = QueriesFromJson(QueriesToJson(make_cases()), robot, "the new cases");
  bool prefix = held.size() <= all.size();
  for (size_t i = 0; prefix && i < held.size(); ++i) prefix = SameQuery(held[i], all[i]);
  if (!prefix) {
    throw Error(fmt::format(
        "{}: its {} cases are not the first of the {} cases now asked for; use another --out "
        "folder",
        queries_path, held.size(), all.size()));
  }
  fmt::print(stderr, "note: {}: growing from {} to {} cases; finished cases are kept\n", dir,
             configured, all.size());
  WriteFileAtomic(queries_path, QueriesToJson(all) + "\n");
  WriteFileAtomic(dir + "/" + kConfig, config_json);
  return all;
}

}  // namespace

ResultsFolder ResultsFolder::Open(const std::string& dir, const std::string& config_json,
                                  const std::function<std::vector<Query>()>& make_cases,
                                  const Robot& robot) {
  if (dir.empty()) throw Error("ResultsFolder: empty folder name");
  ResultsFolder f;
  f.dir_ = dir;
  const std::string config_path = dir + "/" + kConfig;
  const std::string queries_path = dir + "/" + kQueries;
  const std::string records_path = dir + "/" + kRecords;
  const int wanted = json::parse(config_json).at("cases").get<int>();
  MakeDirs(dir);
  int configured = wanted;
  if (Exists(config_path)) {
    configured = CheckConfig(dir, ReadFile(config_path), config_json);
    if (configured > wanted) {
      throw Error(fmt::format(
          "{}: holds results of another configuration (cases {} there, {} now); a folder grows "
          "to more cases, never fewer: use --cases {} or another --out folder",
          dir, configured, wanted, configured));
    }
  } else if (Exists(records_path)) {
    throw Error(dir + ": has " + kRecords + " but no " + kConfig +
                "; not a results folder of this program (use another --out)");
  } else {
    // a new folder: the cases first, so that config.json marks a usable folder
    WriteFileAtomic(queries_path, QueriesToJson(make_cases()) + "\n");
    WriteFileAtomic(config_path, config_json);
  }
  if (!Exists(queries_path)) {
    WriteFileAtomic(queries_path, QueriesToJson(make_cases()) + "\n");
  }
  f.cases_ = QueriesFromJson(ReadFile(queries_path), robot, queries_path);
  if (configured < wanted) {
    f.cases_ = Grow(dir, f.cases_, configured, config_json, make_cases, robot);
  }
  if (static_cast<int>(f.cases_.size()) != wanted) {
    throw Error(fmt::format("{}: holds {} cases, the configuration {}", queries_path,
                            f.cases_.size(), wanted));
  }

  // records; a last line without its newline was cut short by an interruption
  if (Exists(records_path)) {
    const std::string text = ReadFile(records_path);
    std::set<int> seen;
    size_t begin = 0, kept = 0;
    int line_number = 0;
    while (begin < text.size()) {
      const size_t end = text.find('\n', begin);
      ++line_number;
      if (end == std::string::npos) {
        fmt::print(stderr,
                   "note: {}: dropping an incomplete last line (an interrupted write); that case "
                   "is redone\n",
                   records_path);
        WriteFileAtomic(records_path, text.substr(0, kept));
        break;
      }
      const std::string line = text.substr(begin, end - begin);
      begin = end + 1;
      if (line.empty()) {
        kept = begin;
        continue;
      }
      const std::string where = fmt::format("{}:{}", records_path, line_number);
      CaseRecord r = CaseRecordFromJson(line, where);
      if (r.index < 0 || r.index >= wanted) {
        throw Error(fmt::format("{}: case {} outside 0..{}", where, r.index, wanted - 1));
      }
      if (!seen.insert(r.index).second) {
        throw Error(fmt::format("{}: a second record of case {}", where, r.index));
      }
      f.records_.push_back(std::move(r));
      kept = begin;
    }
  }
  return f;
}

std::vector<int> ResultsFolder::Pending() const {
  std::vector<bool> done(cases_.size(), false);
  for (const CaseRecord& r : records_) done[r.index] = true;
  std::vector<int> pending;
  for (size_t i = 0; i < done.size(); ++i) {
    if (!done[i]) pending.push_back(static_cast<int>(i));
  }
  return pending;
}

void ResultsFolder::Append(const CaseRecord& record) {
  const std::string path = dir_ + "/" + kRecords;
  const std::string line = CaseRecordToJson(record) + "\n";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw Error("cannot append to '" + path + "': " + std::strerror(errno));
  size_t written = 0;
  while (written < line.size()) {
    const ssize_t n = ::write(fd, line.data() + written, line.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      throw Error("cannot append to '" + path + "': " + std::strerror(err));
    }
    written += static_cast<size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  if (!synced) throw Error("cannot append to '" + path + "': " + std::strerror(err));
  records_.push_back(record);
}

}  // namespace pchekov
