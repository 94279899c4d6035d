// Where the library finds its scenes: PCHEKOV_DATA_DIR, else share/pchekov beside libpchekov.
#include "pchekov/data.h"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "pchekov/error.h"
#include "test_util.h"

namespace pchekov {
namespace {

namespace fs = std::filesystem;

// Sets (or with nullptr unsets) an environment variable for the scope of the object.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    value ? setenv(name, value, 1) : unsetenv(name);
  }
  ~ScopedEnv() { old_ ? setenv(name_, old_->c_str(), 1) : unsetenv(name_); }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// A fresh data folder under /tmp with scenes/{tabletop_a.xml, b.xml}; removed at destruction.
class TempDataDir {
 public:
  TempDataDir() : path_(fs::temp_directory_path() / ("pchekov_data_" + std::to_string(getpid()))) {
    fs::create_directories(path_ / "scenes");
    std::ofstream(path_ / "scenes/tabletop_a.xml") << "<mujoco/>";
    std::ofstream(path_ / "scenes/b.xml") << "<mujoco/>";
  }
  ~TempDataDir() { fs::remove_all(path_); }
  std::string path() const { return path_.string(); }

 private:
  fs::path path_;
};

std::string FindSceneError(const std::string& name) {
  try {
    FindScene(name);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// the build tree mirrors the install: build/share/pchekov beside build/lib, linking the sources
TEST(DataDir, IsShareBesideTheLibraryWithoutTheVariable) {
  const ScopedEnv unset("PCHEKOV_DATA_DIR", nullptr);
  const std::string dir = DataDir();
  EXPECT_EQ(fs::path(dir).filename().string(), "pchekov");
  EXPECT_EQ(fs::path(dir).parent_path().filename().string(), "share");
  EXPECT_TRUE(fs::equivalent(dir + "/scenes", test::SourcePath("scenes"))) << dir;
  EXPECT_TRUE(fs::equivalent(dir + "/models", test::SourcePath("models"))) << dir;
  EXPECT_EQ(FindScene("pole"), dir + "/scenes/tabletop_pole.xml");
  EXPECT_EQ(FindScene("iiwa_shelf"), dir + "/scenes/iiwa_shelf.xml");
  EXPECT_EQ(FindScene("tabletop_container"), dir + "/scenes/tabletop_container.xml");
}

TEST(DataDir, TheVariableOverridesAndAnEmptyOneIsIgnored) {
  const TempDataDir data;
  {
    const ScopedEnv set("PCHEKOV_DATA_DIR", data.path().c_str());
    EXPECT_EQ(DataDir(), data.path());
    EXPECT_EQ(FindScene("a"), data.path() + "/scenes/tabletop_a.xml");
    EXPECT_EQ(FindScene("b"), data.path() + "/scenes/b.xml");
  }
  const ScopedEnv empty("PCHEKOV_DATA_DIR", "");
  EXPECT_NE(DataDir(), data.path());
  EXPECT_EQ(FindScene("pole"), DataDir() + "/scenes/tabletop_pole.xml");
}

TEST(FindScene, AnExistingFileIsItself) {
  const test::TempFile scene("<mujoco/>");
  EXPECT_EQ(FindScene(scene.path()), scene.path());
}

TEST(FindScene, AnUnknownNameNamesTheFolderAndItsScenes) {
  const TempDataDir data;
  const ScopedEnv set("PCHEKOV_DATA_DIR", data.path().c_str());
  EXPECT_EQ(FindSceneError("pole"),
            "no scene file 'pole', nor a scene of that name in " + data.path() +
                "/scenes (it holds: a, b); give a scene file's path, one of those names, or set "
                "PCHEKOV_DATA_DIR to a folder with scenes/");
  const ScopedEnv missing("PCHEKOV_DATA_DIR", "/nonexistent");
  EXPECT_EQ(FindSceneError("a"),
            "no scene file 'a', nor a scene of that name in /nonexistent/scenes, which does not "
            "exist; give a scene file's path, or set PCHEKOV_DATA_DIR to a folder with scenes/");
}

// a name with a '/' is a path, which must be a file
TEST(FindScene, AMissingPathIsNotSearchedFor) {
  EXPECT_EQ(FindSceneError("/nonexistent/pole.xml"),
            "no scene file '/nonexistent/pole.xml'; give an existing MJCF file or a scene name");
  const TempDataDir data;
  EXPECT_EQ(FindSceneError(data.path() + "/scenes"),
            "no scene file '" + data.path() + "/scenes'; give an existing MJCF file or a scene name");
}

}  // namespace
}  // namespace pchekov
