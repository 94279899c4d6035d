#include "pchekov/render.h"

#include <dirent.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>

#include "pchekov/error.h"
#include "test_util.h"

namespace pchekov {
namespace {

using test::ProbeArmXml;
using test::SourcePath;
using test::TempFile;

// a red box (emission only, no lights) in front of a fixed camera, on the black background;
// the off-screen buffer of the model is smaller than the frames rendered from it
constexpr char kBoxScene[] = R"(
<mujoco>
  <visual>
    <global offwidth="64" offheight="48"/>
    <headlight ambient="0 0 0" diffuse="0 0 0" specular="0 0 0"/>
  </visual>
  <asset>
    <material name="red" rgba="1 0 0 1" emission="1" specular="0" shininess="0" reflectance="0"/>
  </asset>
  <worldbody>
    <camera name="front" pos="0 -2 0" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <geom name="box" type="box" size="0.2 0.2 0.2" material="red"/>
  </worldbody>
</mujoco>
)";

ModelPtr LoadModel(const std::string& xml) {
  const TempFile file(xml);
  char error[1000] = "";
  ModelPtr m(mj_loadXML(file.path().c_str(), nullptr, error, sizeof(error)), mj_deleteModel);
  EXPECT_TRUE(m) << error;
  return m;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

double Variance(const Image& image) {
  double sum = 0, sum2 = 0;
  for (unsigned char c : image.rgb) sum += c, sum2 += double(c) * c;
  const double n = image.rgb.size();
  return sum2 / n - (sum / n) * (sum / n);
}

int DifferentPixels(const Image& a, const Image& b) {
  int count = 0;
  for (size_t i = 0; i < a.rgb.size(); i += 3) {
    count += std::abs(a.rgb[i] - b.rgb[i]) + std::abs(a.rgb[i + 1] - b.rgb[i + 1]) +
                 std::abs(a.rgb[i + 2] - b.rgb[i + 2]) > 30;
  }
  return count;
}

// a fresh empty folder under /tmp, removed (with its files) at destruction
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = "/tmp/pchekov_render_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
    ::mkdir(path_.c_str(), 0755);
  }
  ~TempDir() { Remove(path_); }
  const std::string& path() const { return path_; }
  std::set<std::string> Files(const std::string& sub = "") const {
    std::set<std::string> names;
    if (DIR* d = ::opendir((path_ + sub).c_str())) {
      while (dirent* e = ::readdir(d)) {
        if (std::string(e->d_name) != "." && std::string(e->d_name) != "..") names.insert(e->d_name);
      }
      ::closedir(d);
    }
    return names;
  }

 private:
  static void Remove(const std::string& path) {
    if (DIR* d = ::opendir(path.c_str())) {
      while (dirent* e = ::readdir(d)) {
        const std::string name = e->d_name;
        if (name != "." && name != "..") Remove(path + "/" + name);
      }
      ::closedir(d);
      ::rmdir(path.c_str());
    } else {
      std::remove(path.c_str());
    }
  }
  std::string path_;
};

// a short plan on the pole scene: home to home + 0.4 rad on s0 and e1, small covariances,
// made-up risks and bounds
RiskPanel PolePlan(const Robot& robot, double position_std = 0.03) {
  RiskPanel plan;
  plan.planner = "p-chekov";
  Eigen::VectorXd goal = robot.HomeArm();
  goal[0] += 0.4;
  goal[3] += 0.4;
  plan.trajectory = TimeParameterize(Resample({robot.HomeArm(), goal}, 6), 0.2);
  const int n = plan.trajectory.size();
  for (int t = 0; t < n; ++t) {
    plan.covariance.push_back(Eigen::MatrixXd::Identity(7, 7) * std::pow(position_std * (1 + 0.3 * t), 2));
    plan.risk.push_back(1e-4 * (t + 1) * (t + 1));
    plan.bound.push_back(0.1 / n);
  }
  for (int t = 0; t + 1 < n; ++t) {
    plan.segment_risk.push_back(2e-4 * (t + 1));
    plan.segment_bound.push_back(0.1 / (n - 1));
  }
  plan.chance = 0.1;
  plan.total_risk = 0.004;
  return plan;
}

// three noisy executions of `plan`: end-effector traces offset from the nominal one, the last
// one colliding at 0.5 s
ExecutionResult PoleExecutions(const Robot& robot, const RiskPanel& plan) {
  ExecutionResult e;
  e.trace_dt = 0.02;
  DataPtr d = robot.MakeData();
  for (int i = 0; i < 3; ++i) {
    ExecutionRun run;
    run.index = i;
    for (double t = 0; t <= plan.trajectory.duration() + 1e-9; t += e.trace_dt) {
      const Eigen::Vector3d p = robot.EndEffectorPose(d.get(), Sample(plan.trajectory, t).q).translation();
      run.end_effector_trace.push_back(p + Eigen::Vector3d(0, 0.03 * (i - 1), 0.02 * std::sin(5 * t + i)));
    }
    e.runs.push_back(run);
  }
  e.runs[2].collided = true;
  e.runs[2].first_collision_time = 0.5;
  return e;
}

// `plan` shown with `executions` (null: none)
RiskPanel Shown(RiskPanel plan, const ExecutionResult* executions) {
  plan.execution = executions;
  return plan;
}

RiskVideoSettings SmallVideo() {
  RiskVideoSettings s;
  s.width = 160;
  s.height = 120;
  s.fps = 5;
  s.hold_seconds = 0;
  return s;
}

TEST(Render, BoxFrameHasTheBoxAtTheCentreAndBackgroundInTheCorners) {
  const ModelPtr m = LoadModel(kBoxScene);
  DataPtr d(mj_makeData(m.get()), mj_deleteData);
  Renderer renderer(m.get(), 160, 120);
  const Image image = renderer.Render(d.get(), ParseCamera("front", m.get()));
  ASSERT_EQ(image.width, 160);
  ASSERT_EQ(image.height, 120);
  ASSERT_EQ(image.rgb.size(), 160u * 120 * 3);
  // the box spans about +-16 pixels around the centre (fovy 45 deg, front face 1.8 m away)
  for (int y = 60 - 10; y <= 60 + 10; ++y) {
    for (int x = 80 - 10; x <= 80 + 10; ++x) {
      const unsigned char* p = image.Pixel(x, y);
      ASSERT_GT(p[0], 240) << x << "," << y;
      ASSERT_LT(p[1], 16) << x << "," << y;
      ASSERT_LT(p[2], 16) << x << "," << y;
    }
  }
  // nothing outside +-22 pixels: the background
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 160; ++x) {
      if (std::abs(x - 80) < 22 && std::abs(y - 60) < 22) continue;
      const unsigned char* p = image.Pixel(x, y);
      ASSERT_LT(p[0] + p[1] + p[2], 30) << x << "," << y;
    }
  }
  // the same input renders the same frame, from this renderer and from a new one
  EXPECT_EQ(renderer.Render(d.get(), ParseCamera("front", m.get())).rgb, image.rgb);
  Renderer other(m.get(), 160, 120);
  EXPECT_EQ(other.Render(d.get(), ParseCamera("front", m.get())).rgb, image.rgb);
  // a free camera looking at the box from the same place sees the same square
  const Image free = renderer.Render(
      d.get(), ParseCamera("lookat=0,0,0;distance=2;azimuth=90;elevation=0", m.get()));
  EXPECT_GT(free.Pixel(80, 60)[0], 240);
  EXPECT_LT(free.Pixel(2, 2)[0], 10);
}

TEST(Render, PngRoundTrip) {
  Image image;
  image.width = 3;
  image.height = 2;
  image.rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  const TempDir dir;
  const std::string path = dir.path() + "/a.png";
  WritePng(image, path);
  const Image read = ReadPng(path);
  EXPECT_EQ(read.width, 3);
  EXPECT_EQ(read.height, 2);
  EXPECT_EQ(read.rgb, image.rgb);
  EXPECT_EQ(dir.Files(), std::set<std::string>{"a.png"});
}

TEST(Render, BadSizesAndCamerasAreErrors) {
  const ModelPtr m = LoadModel(kBoxScene);
  EXPECT_NE(ErrorOf([&] { Renderer(m.get(), 0, 120); }).find("width 0"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { Renderer(m.get(), 160, 5000); }).find("height 5000"), std::string::npos);
  const std::string unknown = ErrorOf([&] { ParseCamera("side", m.get()); });
  EXPECT_NE(unknown.find("no camera 'side'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("cameras: front"), std::string::npos) << unknown;
  EXPECT_NE(ErrorOf([&] { ParseCamera("lookat=0,0;distance=2", m.get()); }).find("3 values"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ParseCamera("zoom=2", m.get()); }).find("unknown key 'zoom'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ParseCamera("distance=-1", m.get()); }).find("not positive"),
            std::string::npos);
  // omitted free-camera keys take the model's defaults
  const CameraSpec c = ParseCamera("distance=3", m.get());
  EXPECT_TRUE(c.name.empty());
  EXPECT_EQ(c.distance, 3);
  EXPECT_FLOAT_EQ(c.azimuth, m->vis.global.azimuth);
}

TEST(Render, GhostsLieAlongThePrincipalAxesAndAreCheckedForCollision) {
  // the probe (a sphere 0.4 m out along x) swings in y with s0; an obstacle sits on its +y side
  const TempFile xml(ProbeArmXml("type=\"sphere\" size=\"0.03\"",
                                 R"(<geom type="sphere" size="0.05" pos="0.4 0.12 0.1"/>)"));
  const Robot robot = Robot::Load(xml.path());
  const CollisionChecker checker(robot);
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(7, 7);
  covariance(0, 0) = 0.1 * 0.1;
  const Eigen::VectorXd mean = Eigen::VectorXd::Zero(7);
  ASSERT_FALSE(checker.InCollision(mean));
  const std::vector<Ghost> ghosts = MakeGhosts(checker, mean, covariance, 2.0, 3);
  ASSERT_EQ(ghosts.size(), 2u);  // one axis with variance
  for (const Ghost& g : ghosts) {
    EXPECT_NEAR(std::abs(g.q[0]), 0.2, 1e-12);
    EXPECT_NEAR(g.q.tail(6).norm(), 0, 1e-12);
    EXPECT_EQ(g.colliding, g.q[0] > 0) << g.q[0];
  }
  EXPECT_THROW(MakeGhosts(checker, mean, Eigen::MatrixXd::Zero(6, 6), 2.0, 2), Error);
}

TEST(Render, ShortVideoDecodesWithTheExpectedFramesAndSize) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  const CollisionChecker checker(robot);
  const RiskPanel plan = PolePlan(robot);
  const ExecutionResult executions = PoleExecutions(robot, plan);
  RiskRenderer renderer(checker, {Shown(plan, &executions)}, SmallVideo());
  ASSERT_EQ(renderer.frame_count(), 6);  // 1 s at 5 fps, both ends
  const TempDir dir;
  const std::string out = dir.path() + "/risk.mp4";
  int calls = 0;
  WriteRiskVideo(renderer, RenderOutput::FromPath(out), [&](int done, int total) {
    EXPECT_EQ(done, ++calls);
    EXPECT_EQ(total, 6);
  });
  EXPECT_EQ(calls, 6);
  EXPECT_EQ(dir.Files(), (std::set<std::string>{"risk.mp4", "risk.png"}));
  const std::string command = "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                              "stream=nb_read_frames,width,height -of csv=p=0 '" + out + "'";
  FILE* probe = ::popen(command.c_str(), "r");
  ASSERT_TRUE(probe);
  char line[256] = "";
  ASSERT_TRUE(std::fgets(line, sizeof(line), probe));
  EXPECT_EQ(::pclose(probe), 0);
  EXPECT_EQ(std::string(line), "160,120,6\n");
  const Image summary = ReadPng(dir.path() + "/risk.png");
  EXPECT_EQ(summary.width, 160);
  EXPECT_EQ(summary.height, 120);

  // the same frames as PNG files in a folder, and from a pattern
  WriteRiskVideo(renderer, RenderOutput::FromPath(dir.path() + "/frames/"));
  EXPECT_EQ(dir.Files("/frames").size(), 6u);
  EXPECT_EQ(dir.Files("/frames").count("frame_00005.png"), 1u);
  EXPECT_EQ(ReadPng(dir.path() + "/frames/frame_00003.png").rgb, renderer.Frame(3).rgb);
  EXPECT_EQ(ReadPng(dir.path() + "/frames.png").rgb, summary.rgb);
  const RenderOutput pattern = RenderOutput::FromPath(dir.path() + "/f_%03d.png");
  EXPECT_EQ(pattern.FramePath(7), dir.path() + "/f_007.png");
  EXPECT_EQ(pattern.summary, dir.path() + "/f_summary.png");
}

TEST(Render, SummaryOfAFixedPlanShowsGhostsTracesAndTheFigure) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  const CollisionChecker checker(robot);
  const RiskPanel plan = PolePlan(robot);
  const ExecutionResult executions = PoleExecutions(robot, plan);
  RiskVideoSettings settings = SmallVideo();
  settings.width = 320;
  settings.height = 240;
  settings.summary_waypoints = 4;
  const Image full = RiskRenderer(checker, {Shown(plan, &executions)}, settings).Summary();
  const TempDir dir;
  WritePng(full, dir.path() + "/summary.png");
  const Image read = ReadPng(dir.path() + "/summary.png");
  EXPECT_EQ(read.rgb, full.rgb);
  EXPECT_GT(Variance(read), 200);  // not blank

  // deterministic, and each part of the picture shows: ghosts, traces, risk figure
  EXPECT_EQ(RiskRenderer(checker, {Shown(plan, &executions)}, settings).Summary().rgb, full.rgb);
  RiskPanel no_ghosts = plan;
  no_ghosts.covariance.clear();
  EXPECT_GT(DifferentPixels(full, RiskRenderer(checker, {Shown(no_ghosts, &executions)}, settings).Summary()), 200);
  EXPECT_GT(DifferentPixels(full, RiskRenderer(checker, {Shown(plan, nullptr)}, settings).Summary()), 20);
  RiskPanel no_risk = plan;
  no_risk.risk.clear();
  no_risk.bound.clear();
  no_risk.segment_risk.clear();
  no_risk.segment_bound.clear();
  EXPECT_GT(DifferentPixels(full, RiskRenderer(checker, {Shown(no_risk, &executions)}, settings).Summary()), 1000);

  // two plans side by side
  const RiskPanel wide = PolePlan(robot, 0.08);
  const Image split = RiskRenderer(checker, {Shown(plan, &executions), Shown(wide, nullptr)}, settings).Summary();
  EXPECT_EQ(split.width, 320);
  EXPECT_GT(Variance(split), 200);
}

TEST(Render, BadInputIsAnErrorAndLeavesNothingBehind) {
  const Robot robot = Robot::Load(SourcePath("scenes/tabletop_pole.xml"));
  const CollisionChecker checker(robot);
  const RiskPanel plan = PolePlan(robot);
  RiskVideoSettings s = SmallVideo();

  s.camera = "side";
  const std::string camera = ErrorOf([&] { RiskRenderer(checker, {Shown(plan, nullptr)}, s); });
  EXPECT_NE(camera.find("no camera 'side'"), std::string::npos) << camera;
  EXPECT_NE(camera.find("workspace, overhead"), std::string::npos) << camera;
  s = SmallVideo();
  s.width = 0;
  EXPECT_NE(ErrorOf([&] { RiskRenderer(checker, {Shown(plan, nullptr)}, s); }).find("width 0"),
            std::string::npos);
  s = SmallVideo();
  s.fps = 0;
  EXPECT_NE(ErrorOf([&] { RiskRenderer(checker, {Shown(plan, nullptr)}, s); }).find("fps 0"),
            std::string::npos);
  RiskPanel bad = plan;
  bad.risk.pop_back();
  EXPECT_NE(ErrorOf([&] { RiskRenderer(checker, {Shown(bad, nullptr)}, SmallVideo()); }).find("'risk' has 5"),
            std::string::npos);
  bad = plan;
  bad.trajectory = Trajectory();
  EXPECT_THROW(RiskRenderer(checker, {Shown(bad, nullptr)}, SmallVideo()), Error);
  EXPECT_THROW(RiskRenderer(checker, {}, SmallVideo()), Error);
  EXPECT_THROW(RenderOutput::FromPath("renders/a.avi"), Error);
  EXPECT_THROW(RenderOutput::FromPath("renders/a.png"), Error);      // a still needs a pattern
  EXPECT_THROW(RenderOutput::FromPath("renders/a_%d%d.png"), Error);

  const TempDir dir;
  RiskRenderer renderer(checker, {Shown(plan, nullptr)}, SmallVideo());
  // a missing folder: reported before rendering, nothing made
  const std::string missing = ErrorOf([&] {
    WriteRiskVideo(renderer, RenderOutput::FromPath(dir.path() + "/no/such/folder/a.mp4"));
  });
  EXPECT_NE(missing.find("cannot write"), std::string::npos) << missing;
  EXPECT_NE(missing.find("a.png"), std::string::npos) << missing;
  // the summary's rename fails after the whole video was made (a folder is in the way):
  // nothing new is left
  ::mkdir((dir.path() + "/b.png").c_str(), 0755);
  std::fclose(std::fopen((dir.path() + "/b.png/keep").c_str(), "w"));
  const std::string blocked = ErrorOf([&] {
    WriteRiskVideo(renderer, RenderOutput::FromPath(dir.path() + "/b.mp4"));
  });
  EXPECT_NE(blocked.find("cannot write"), std::string::npos) << blocked;
  EXPECT_EQ(dir.Files(), std::set<std::string>{"b.png"});
  // a frame's rename fails after the summary's (a folder is in the way of frame 2): the new
  // summary and the frames before stay, complete (removing them would lose the previous
  // versions too), and no temporary is left
  std::ofstream(dir.path() + "/e.png") << "previous";
  ::mkdir((dir.path() + "/e").c_str(), 0755);
  ::mkdir((dir.path() + "/e/frame_00002.png").c_str(), 0755);
  std::fclose(std::fopen((dir.path() + "/e/frame_00002.png/keep").c_str(), "w"));
  const std::string frame_blocked = ErrorOf([&] {
    WriteRiskVideo(renderer, RenderOutput::FromPath(dir.path() + "/e/"));
  });
  EXPECT_NE(frame_blocked.find("cannot write"), std::string::npos) << frame_blocked;
  EXPECT_EQ(dir.Files(), (std::set<std::string>{"b.png", "e", "e.png"}));
  EXPECT_EQ(dir.Files("/e"),
            (std::set<std::string>{"frame_00000.png", "frame_00001.png", "frame_00002.png"}));
  std::ifstream summary(dir.path() + "/e.png", std::ios::binary);
  std::string magic(4, '\0');
  summary.read(&magic[0], 4);
  EXPECT_EQ(magic, "\x89PNG");
  std::remove((dir.path() + "/e.png").c_str());
  // odd sizes do not fit H.264's yuv420p
  s = SmallVideo();
  s.width = 161;
  RiskRenderer odd(checker, {Shown(plan, nullptr)}, s);
  EXPECT_NE(ErrorOf([&] { WriteRiskVideo(odd, RenderOutput::FromPath(dir.path() + "/c.mp4")); })
                .find("even width and height"),
            std::string::npos);
  EXPECT_EQ(dir.Files(), (std::set<std::string>{"b.png", "e"}));
}

}  // namespace
}  // namespace pchekov
