#include "pchekov/data.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <vector>

#include "pchekov/error.h"

namespace pchekov {
namespace fs = std::filesystem;
namespace {

const int kAnchor = 0;  // an address inside this library, for dladdr
const std::string kTabletop = "tabletop_";  // the prefix a scene name may leave out

bool IsFile(const fs::path& path) {
  std::error_code error;
  return fs::is_regular_file(path, error);
}

// "pole, container, ...": the names FindScene accepts for the scenes in `dir`
std::string SceneNames(const fs::path& dir) {
  std::vector<std::string> names;
  std::error_code error;
  for (fs::directory_iterator it(dir, error), end; !error && it != end; it.increment(error)) {
    if (it->path().extension() != ".xml") continue;
    std::string name = it->path().stem().string();
    if (name.rfind(kTabletop, 0) == 0) name.erase(0, kTabletop.size());
    names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ", ") + name;
  return text.empty() ? "none" : text;
}

}  // namespace

std::string DataDir() {
  if (const char* dir = std::getenv("PCHEKOV_DATA_DIR"); dir && *dir) return dir;
  Dl_info info;
  if (!dladdr(&kAnchor, &info) || !info.dli_fname || !*info.dli_fname) {
    throw Error("DataDir: cannot tell where libpchekov was loaded from; set PCHEKOV_DATA_DIR to "
                "the folder holding scenes/ and models/ (share/pchekov of an install)");
  }
  std::error_code error;
  fs::path library = fs::canonical(info.dli_fname, error);
  if (error) library = info.dli_fname;
  return (library.parent_path() / PCHEKOV_LIB_TO_DATA).lexically_normal().string();
}

std::string FindScene(const std::string& name_or_path) {
  if (IsFile(name_or_path)) return name_or_path;
  if (name_or_path.find('/') != std::string::npos) {
    throw Error("no scene file '" + name_or_path + "'; give an existing MJCF file or a scene name");
  }
  const fs::path dir = fs::path(DataDir()) / "scenes";
  for (const std::string& file : {name_or_path + ".xml", kTabletop + name_or_path + ".xml"}) {
    if (IsFile(dir / file)) return (dir / file).string();
  }
  const std::string missing = "no scene file '" + name_or_path + "', nor a scene of that name in " +
                              dir.string();
  std::error_code error;
  if (!fs::is_directory(dir, error)) {
    throw Error(missing + ", which does not exist; give a scene file's path, or set "
                "PCHEKOV_DATA_DIR to a folder with scenes/");
  }
  throw Error(missing + " (it holds: " + SceneNames(dir) + "); give a scene file's path, one of " +
              "those names, or set PCHEKOV_DATA_DIR to a folder with scenes/");
}

std::string DefaultCacheDir() {
  if (const char* dir = std::getenv("PCHEKOV_CACHE_DIR"); dir && *dir) return dir;
  if (const char* dir = std::getenv("XDG_CACHE_HOME"); dir && *dir) {
    return std::string(dir) + "/pchekov";
  }
  if (const char* home = std::getenv("HOME"); home && *home) {
    return std::string(home) + "/.cache/pchekov";
  }
  throw Error("no roadmap cache folder: name one, or set PCHEKOV_CACHE_DIR or HOME");
}

}  // namespace pchekov
