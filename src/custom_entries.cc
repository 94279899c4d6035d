#include "custom_entries.h"

#include <sstream>

namespace pchekov {
namespace internal {

std::optional<std::string> CustomText(const mjModel* m, const std::string& name) {
  const int id = mj_name2id(m, mjOBJ_TEXT, name.c_str());
  if (id < 0) return std::nullopt;
  return std::string(m->text_data + m->text_adr[id]);
}

std::optional<std::vector<double>> CustomNumeric(const mjModel* m, const std::string& name) {
  const int id = mj_name2id(m, mjOBJ_NUMERIC, name.c_str());
  if (id < 0) return std::nullopt;
  const mjtNum* data = m->numeric_data + m->numeric_adr[id];
  return std::vector<double>(data, data + m->numeric_size[id]);
}

namespace {

std::vector<std::string> NamesBetween(const mjModel* m, mjtObj type, int count,
                                      const std::string& prefix, const std::string& suffix) {
  std::vector<std::string> found;
  for (int id = 0; id < count; ++id) {
    const char* raw = mj_id2name(m, type, id);
    const std::string name = raw ? raw : "";
    if (name.size() > prefix.size() + suffix.size() && name.compare(0, prefix.size(), prefix) == 0 &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      found.push_back(name.substr(prefix.size(), name.size() - prefix.size() - suffix.size()));
    }
  }
  return found;
}

}  // namespace

std::vector<std::string> CustomTextsBetween(const mjModel* m, const std::string& prefix,
                                            const std::string& suffix) {
  return NamesBetween(m, mjOBJ_TEXT, m->ntext, prefix, suffix);
}

std::vector<std::string> CustomNumericsBetween(const mjModel* m, const std::string& prefix,
                                               const std::string& suffix) {
  return NamesBetween(m, mjOBJ_NUMERIC, m->nnumeric, prefix, suffix);
}

std::vector<std::string> Words(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> words;
  for (std::string word; in >> word;) words.push_back(word);
  return words;
}

}  // namespace internal
}  // namespace pchekov
