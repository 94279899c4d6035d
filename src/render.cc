#include "pchekov/render.h"

#include <GL/osmesa.h>
#include <fcntl.h>
#include <png.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "pchekov/error.h"
#include "pchekov/io.h"
#include "subprocess.h"

extern char** environ;

namespace pchekov {
namespace {

// colors (rgba)
constexpr float kGhostFree[4] = {0.20f, 0.85f, 0.35f, 0.22f};
constexpr float kGhostHit[4] = {0.95f, 0.10f, 0.08f, 0.50f};
constexpr float kNominalArm[4] = {0.78f, 0.80f, 0.86f, 1.0f};
constexpr float kTraceFree[4] = {0.15f, 0.55f, 0.95f, 0.75f};
constexpr float kTraceHit[4] = {0.95f, 0.20f, 0.10f, 0.95f};
constexpr float kCollisionMark[4] = {1.0f, 0.05f, 0.05f, 1.0f};
constexpr float kNominalPath[4] = {1.0f, 0.85f, 0.10f, 1.0f};

std::string CameraNames(const mjModel* m) {
  std::string names;
  for (int i = 0; i < m->ncam; ++i) {
    const char* name = mj_id2name(m, mjOBJ_CAMERA, i);
    names += (names.empty() ? "" : ", ") + (name ? std::string(name) : fmt::format("camera{}", i));
  }
  return names.empty() ? "none" : names;
}

// `text` into one of MuJoCo's fixed-size figure strings, cut to fit and terminated
template <size_t N>
void SetText(char (&out)[N], const std::string& text) {
  *fmt::format_to_n(out, N - 1, "{}", text).out = '\0';
}

int FontScale(int height) {
  if (height <= 540) return mjFONTSCALE_100;
  if (height <= 900) return mjFONTSCALE_150;
  return mjFONTSCALE_200;
}

void CheckSize(const std::string& where, int width, int height) {
  for (auto [name, v] : {std::pair<const char*, int>{"width", width}, {"height", height}}) {
    if (v < 1 || v > kMaxRenderSize) {
      throw Error(
          fmt::format("{}: {} {} is outside [1, {}] pixels", where, name, v, kMaxRenderSize));
    }
  }
}

std::string Dirname(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

bool IsDirectory(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// a fresh temporary name beside `path`
std::string TempPath(const std::string& path) {
  static int counter = 0;
  return fmt::format("{}.tmp.{}.{}", path, ::getpid(), counter++);
}

// fails early, with the reason, when nothing can be created in `path`'s folder
void CheckWritable(const std::string& path) {
  const std::string dir = Dirname(path);
  const std::string probe = TempPath(path);
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) {
    throw Error("cannot write '" + path + "': " + std::strerror(errno) +
                (IsDirectory(dir) ? "" : " (no folder '" + dir + "')"));
  }
  ::close(fd);
  std::remove(probe.c_str());
}

// removes the files it holds unless released (the atomic-output guard)
class Cleanup {
 public:
  ~Cleanup() {
    for (auto it = paths_.rbegin(); it != paths_.rend(); ++it) {
      if (std::remove(it->c_str()) != 0 && errno != ENOENT) ::rmdir(it->c_str());
    }
  }
  void Add(const std::string& path) { paths_.push_back(path); }
  void Release() { paths_.clear(); }

 private:
  std::vector<std::string> paths_;
};

void Rename(const std::string& from, const std::string& to) {
  if (std::rename(from.c_str(), to.c_str()) != 0) {
    throw Error("cannot write '" + to + "': " + std::strerror(errno));
  }
}

// writes a PNG to `path` (no temporary file)
void WritePngDirect(const Image& image, const std::string& path, const std::string& target) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw Error("cannot write '" + target + "': " + std::strerror(errno));
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  png.width = image.width;
  png.height = image.height;
  png.format = PNG_FORMAT_RGB;
  const bool ok = png_image_write_to_stdio(&png, f, 0, image.rgb.data(), 0, nullptr) != 0;
  const std::string message = png.message;
  png_image_free(&png);
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(path.c_str());
    throw Error("cannot write '" + target + "': " + (ok ? std::strerror(errno) : message));
  }
}

void CheckImage(const Image& image, const std::string& where) {
  if (image.width < 1 || image.height < 1 ||
      image.rgb.size() != static_cast<size_t>(3 * image.width * image.height)) {
    throw Error(fmt::format("{}: image of {}x{} has {} bytes", where, image.width, image.height,
                            image.rgb.size()));
  }
}

// --- ffmpeg: raw RGB frames in, H.264 MP4 out -------------------------------------------------

class FfmpegWriter {
 public:
  // starts ffmpeg writing `path` (an MP4, whatever its name) from width x height frames
  FfmpegWriter(const std::string& path, const std::string& target, int width, int height,
               double fps)
      : target_(target) {
    // a socket instead of a pipe: send(MSG_NOSIGNAL) reports a dead ffmpeg as an error instead
    // of raising SIGPIPE
    int fds[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM, 0, fds) != 0) {
      throw Error("WriteRiskVideo: socketpair: " + std::string(std::strerror(errno)));
    }
    char log_template[] = "/tmp/pchekov_ffmpeg_XXXXXX";
    const int log_fd = ::mkstemp(log_template);
    if (log_fd < 0) {
      ::close(fds[0]);
      ::close(fds[1]);
      throw Error("WriteRiskVideo: cannot make a temporary file for ffmpeg's messages");
    }
    ::close(log_fd);
    log_path_ = log_template;
    const std::vector<std::string> args = {
        "ffmpeg", "-nostdin", "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo",
        "-pix_fmt", "rgb24", "-s", fmt::format("{}x{}", width, height), "-r",
        fmt::format("{:g}", fps), "-i", "pipe:0", "-an", "-c:v", "libx264", "-preset",
        "veryfast", "-crf", "20", "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4",
        path};
    try {
      ffmpeg_ = std::make_unique<internal::Subprocess>(args, fds[1], log_path_, "",
                                                       std::vector<int>{fds[0]});
    } catch (const Error& e) {
      ::close(fds[0]);
      ::close(fds[1]);
      std::remove(log_path_.c_str());
      throw Error("WriteRiskVideo: " + std::string(e.what()) + "; tools/setup.sh installs it");
    }
    ::close(fds[1]);
    fd_ = fds[0];
  }

  ~FfmpegWriter() {
    if (fd_ >= 0) ::close(fd_);
    ffmpeg_.reset();  // waits for it
    if (!log_path_.empty()) std::remove(log_path_.c_str());
  }

  void Write(const Image& image) {
    const unsigned char* p = image.rgb.data();
    size_t left = image.rgb.size();
    while (left > 0) {
      const ssize_t n = ::send(fd_, p, left, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) Fail("ffmpeg stopped reading frames");
      p += n;
      left -= n;
    }
  }

  // closes the input and waits; throws unless ffmpeg exited with status 0
  void Finish() {
    ::close(fd_);
    fd_ = -1;
    const std::string failure = ffmpeg_->Wait();
    if (!failure.empty()) Fail("ffmpeg " + failure);
  }

 private:
  [[noreturn]] void Fail(const std::string& what) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    ffmpeg_->Wait();  // returns at once when it has already been waited for
    const std::string last = ffmpeg_->LastLogLine();
    throw Error("cannot write '" + target_ + "': " + what + (last.empty() ? "" : ": " + last));
  }

  std::string target_;
  std::string log_path_;
  std::unique_ptr<internal::Subprocess> ffmpeg_;
  int fd_ = -1;
};

// one mjvGeom of the decor category appended to scn (false when the scene is full)
mjvGeom* AddGeom(mjvScene* scn, int type, const float rgba[4]) {
  if (scn->ngeom >= scn->maxgeom) return nullptr;
  mjvGeom* g = scn->geoms + scn->ngeom++;
  mjv_initGeom(g, type, nullptr, nullptr, nullptr, rgba);
  g->category = mjCAT_DECOR;
  g->objtype = mjOBJ_UNKNOWN;
  g->objid = -1;
  g->segid = -1;
  g->transparent = rgba[3] < 1;
  return g;
}

void AddLine(mjvScene* scn, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double width,
             const float rgba[4]) {
  if (mjvGeom* g = AddGeom(scn, mjGEOM_LINE, rgba)) {
    mjv_makeConnector(g, mjGEOM_LINE, width, a.x(), a.y(), a.z(), b.x(), b.y(), b.z());
    g->emission = 1;
  }
}

void AddSphere(mjvScene* scn, const Eigen::Vector3d& p, double radius, const float rgba[4]) {
  if (mjvGeom* g = AddGeom(scn, mjGEOM_SPHERE, rgba)) {
    const mjtNum size[3] = {radius, radius, radius};
    const mjtNum pos[3] = {p.x(), p.y(), p.z()};
    mjv_initGeom(g, mjGEOM_SPHERE, size, pos, nullptr, rgba);
    g->category = mjCAT_DECOR;
    g->objtype = mjOBJ_UNKNOWN;
    g->objid = -1;
    g->segid = -1;
    g->emission = 0.6f;
  }
}


}  // namespace

// --- PNG ------------------------------------------------------------------------------------

void WritePng(const Image& image, const std::string& path) {
  CheckImage(image, "WritePng: '" + path + "'");
  if (path.empty()) throw Error("WritePng: empty output path");
  const std::string tmp = TempPath(path);
  WritePngDirect(image, tmp, path);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw Error("cannot write '" + path + "': " + std::strerror(err));
  }
}

Image ReadPng(const std::string& path) {
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, path.c_str())) {
    const std::string message = png.message;
    png_image_free(&png);
    throw Error("cannot read PNG '" + path + "': " + message);
  }
  png.format = PNG_FORMAT_RGB;
  Image image;
  image.width = png.width;
  image.height = png.height;
  image.rgb.resize(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, image.rgb.data(), 0, nullptr)) {
    const std::string message = png.message;
    png_image_free(&png);
    throw Error("cannot read PNG '" + path + "': " + message);
  }
  return image;
}

// --- cameras ------------------------------------------------------------------------------------

CameraSpec ParseCamera(const std::string& text, const mjModel* model) {
  CameraSpec camera;
  if (text.find('=') == std::string::npos) {
    if (text.empty() || mj_name2id(model, mjOBJ_CAMERA, text.c_str()) < 0) {
      throw Error("camera: no camera '" + text + "' in the scene (cameras: " +
                  CameraNames(model) +
                  "; or a free camera 'lookat=x,y,z;distance=d;azimuth=a;elevation=e')");
    }
    camera.name = text;
    return camera;
  }
  // free camera: the model's defaults, then the given keys
  camera.lookat = Eigen::Map<const Eigen::Vector3d>(model->stat.center);
  camera.distance = 1.5 * model->stat.extent;
  camera.azimuth = model->vis.global.azimuth;
  camera.elevation = model->vis.global.elevation;
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ';')) {
    if (item.find_first_not_of(" \t") == std::string::npos) continue;
    const size_t eq = item.find('=');
    if (eq == std::string::npos) {
      throw Error("camera: '" + item + "' is not key=value (keys: lookat, distance, azimuth, "
                  "elevation)");
    }
    std::string key = item.substr(0, eq);
    key.erase(0, key.find_first_not_of(" \t"));
    key.erase(key.find_last_not_of(" \t") + 1);
    const std::string value = item.substr(eq + 1);
    const Eigen::VectorXd v = ParseVector(value, "camera " + key);
    if (key == "lookat") {
      if (v.size() != 3) {
        throw Error(fmt::format("camera lookat: needs 3 values, got {}", v.size()));
      }
      camera.lookat = v;
      continue;
    }
    if (v.size() != 1) throw Error(fmt::format("camera {}: needs 1 value, got {}", key, v.size()));
    if (key == "distance") {
      if (!(v[0] > 0)) throw Error("camera distance: " + value + " is not positive");
      camera.distance = v[0];
    } else if (key == "azimuth") {
      camera.azimuth = v[0];
    } else if (key == "elevation") {
      camera.elevation = v[0];
    } else {
      throw Error("camera: unknown key '" + key + "' (keys: lookat, distance, azimuth, elevation)");
    }
  }
  return camera;
}

// --- Renderer -----------------------------------------------------------------------------------

struct Renderer::Impl {
  const mjModel* model = nullptr;
  ModelPtr render_model{nullptr, mj_deleteModel};  // copy with the off-screen size set
  OSMesaContext context = nullptr;
  std::vector<unsigned char> buffer;  // OSMesa's default framebuffer (RGBA)
  int width = 0, height = 0;
  mjvScene scene;
  mjrContext con;
  mjvOption option;
  mjvCamera camera;
  bool made_scene = false, made_context = false;

  Impl(const mjModel* m, int w, int h, int max_geoms, const RenderQuality& quality)
      : model(m), width(w), height(h) {
    mjv_defaultScene(&scene);
    mjr_defaultContext(&con);
    mjv_defaultOption(&option);
    mjv_defaultCamera(&camera);
    render_model.reset(mj_copyModel(nullptr, m));
    if (!render_model) throw Error("Renderer: mj_copyModel failed");
    render_model->vis.global.offwidth = w;
    render_model->vis.global.offheight = h;
    if (quality.slices > 0) render_model->vis.quality.numslices = quality.slices;
    if (quality.stacks > 0) render_model->vis.quality.numstacks = quality.stacks;
    if (quality.samples >= 0) render_model->vis.quality.offsamples = quality.samples;
    context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (!context) throw Error("Renderer: OSMesaCreateContextExt failed (is libosmesa6 installed?)");
    buffer.resize(static_cast<size_t>(4) * w * h);
    MakeCurrent();
    mjv_makeScene(m, &scene, max_geoms);
    made_scene = true;
    mjr_makeContext(render_model.get(), &con, FontScale(h));
    made_context = true;
    if (!con.offFBO || con.offWidth != w || con.offHeight != h) {
      throw Error(fmt::format("Renderer: MuJoCo could not make a {}x{} off-screen buffer", w, h));
    }
    mjr_setBuffer(mjFB_OFFSCREEN, &con);
    if (con.currentBuffer != mjFB_OFFSCREEN) {
      throw Error("Renderer: the off-screen buffer is not available");
    }
  }

  ~Impl() {
    if (context) MakeCurrentNoThrow();
    if (made_context) mjr_freeContext(&con);
    if (made_scene) mjv_freeScene(&scene);
    if (context) OSMesaDestroyContext(context);
  }

  bool MakeCurrentNoThrow() {
    return OSMesaMakeCurrent(context, buffer.data(), GL_UNSIGNED_BYTE, width, height);
  }
  void MakeCurrent() {
    if (!MakeCurrentNoThrow()) throw Error("Renderer: OSMesaMakeCurrent failed");
  }

  void SetCamera(const CameraSpec& spec) {
    mjv_defaultCamera(&camera);
    if (!spec.name.empty()) {
      const int id = mj_name2id(model, mjOBJ_CAMERA, spec.name.c_str());
      if (id < 0) {
        throw Error("camera: no camera '" + spec.name + "' in the scene (cameras: " +
                    CameraNames(model) + ")");
      }
      camera.type = mjCAMERA_FIXED;
      camera.fixedcamid = id;
      return;
    }
    camera.type = mjCAMERA_FREE;
    for (int i = 0; i < 3; ++i) camera.lookat[i] = spec.lookat[i];
    camera.distance = spec.distance;
    camera.azimuth = spec.azimuth;
    camera.elevation = spec.elevation;
  }

  mjrRect Full() const { return {0, 0, width, height}; }

  // the full viewport, rows flipped to top-down
  Image Read() {
    Image image;
    image.width = width;
    image.height = height;
    std::vector<unsigned char> rows(static_cast<size_t>(3) * width * height);
    mjr_readPixels(rows.data(), nullptr, Full(), &con);
    image.rgb.resize(rows.size());
    const size_t stride = static_cast<size_t>(3) * width;
    for (int y = 0; y < height; ++y) {
      std::memcpy(image.rgb.data() + y * stride, rows.data() + (height - 1 - y) * stride, stride);
    }
    return image;
  }
};

Renderer::Renderer(const mjModel* model, int width, int height, int max_geoms,
                   RenderQuality quality) {
  if (!model) throw Error("Renderer: null model");
  CheckSize("Renderer", width, height);
  if (max_geoms < 1) throw Error(fmt::format("Renderer: max_geoms {} < 1", max_geoms));
  auto bad = [](int v, int lo, int hi, int unset) { return v != unset && (v < lo || v > hi); };
  if (bad(quality.slices, 3, 100, 0) || bad(quality.stacks, 3, 100, 0) ||
      bad(quality.samples, 0, 16, -1)) {
    throw Error(fmt::format(
        "Renderer: quality slices {}, stacks {}, samples {} (slices and stacks 3..100 or 0, "
        "samples 0..16 or -1)",
        quality.slices, quality.stacks, quality.samples));
  }
  impl_ = std::make_unique<Impl>(model, width, height, max_geoms, quality);
  spdlog::debug("renderer: OSMesa context {}x{}, {} geoms, GL renderer {}", width, height,
                max_geoms, reinterpret_cast<const char*>(glGetString(GL_RENDERER)));
}

Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

int Renderer::width() const { return impl_->width; }
int Renderer::height() const { return impl_->height; }
const mjModel* Renderer::model() const { return impl_->model; }

Image Renderer::Render(mjData* d, const CameraSpec& camera) {
  Impl& r = *impl_;
  r.MakeCurrent();
  r.SetCamera(camera);
  mj_kinematics(r.model, d);
  mj_comPos(r.model, d);
  mj_camlight(r.model, d);
  mjv_updateScene(r.model, d, &r.option, nullptr, &r.camera, mjCAT_ALL, &r.scene);
  mjr_render(r.Full(), &r.scene, &r.con);
  return r.Read();
}

// --- ghosts -----------------------------------------------------------------------------------

std::vector<Ghost> MakeGhosts(const CollisionChecker& checker, const Eigen::VectorXd& mean,
                              const Eigen::MatrixXd& covariance, double sigma, int axes) {
  const Robot& robot = checker.robot();
  const int dof = robot.dof();
  if (mean.size() != dof || covariance.rows() != dof || covariance.cols() != dof) {
    throw Error(
        fmt::format("MakeGhosts: mean ({}) and covariance ({}x{}) must have the arm's {} joints",
                    mean.size(), covariance.rows(), covariance.cols(), dof));
  }
  if (!covariance.allFinite() || !mean.allFinite()) throw Error("MakeGhosts: non-finite input");
  std::vector<Ghost> ghosts;
  if (axes <= 0 || !(sigma > 0)) return ghosts;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (covariance + covariance.transpose()));
  // eigenvalues ascending: the largest last
  for (int k = 0; k < std::min(axes, dof); ++k) {
    const int i = dof - 1 - k;
    const double lambda = eig.eigenvalues()[i];
    if (!(lambda > 1e-18)) continue;
    const Eigen::VectorXd step = sigma * std::sqrt(lambda) * eig.eigenvectors().col(i);
    for (double sign : {1.0, -1.0}) {
      Ghost g;
      g.q = (mean + sign * step).cwiseMax(robot.lower_limits()).cwiseMin(robot.upper_limits());
      g.colliding = checker.InCollision(g.q);
      ghosts.push_back(std::move(g));
    }
  }
  return ghosts;
}

// --- RiskRenderer -------------------------------------------------------------------------------

struct RiskRenderer::PanelData {
  RiskPanel plan;
  const ExecutionResult* execution = nullptr;
  std::vector<std::vector<Ghost>> ghosts;       // (T) ghosts of each waypoint
  std::vector<Eigen::Vector3d> nominal_path;    // end-effector positions along the trajectory
  std::vector<std::vector<int>> trace_points;   // per run: decimated trace indices
  std::unique_ptr<mjvFigure> figure;
  int riskiest = 0;                             // waypoint of the largest risk
  bool continuous = false;                      // the plan bounds segment risks
  double duration = 0;                          // (s) of the plan
  double trace_duration = 0;                    // (s) of the longest trace
};

RiskRenderer::RiskRenderer(const CollisionChecker& checker, std::vector<RiskPanel> panels,
                           RiskVideoSettings settings)
    : checker_(checker),
      settings_(std::move(settings)),
      data_(nullptr, mj_deleteData),
      ghost_data_(nullptr, mj_deleteData) {
  const Robot& robot = checker.robot();
  const mjModel* m = robot.model();
  const RiskVideoSettings& s = settings_;
  if (panels.empty() || panels.size() > 2) {
    throw Error(fmt::format("RiskRenderer: {} plans given; 1 or 2 supported", panels.size()));
  }
  CheckSize("RiskRenderer", s.width, s.height);
  if (!(s.fps >= 1 && s.fps <= 240)) {
    throw Error(fmt::format("RiskRenderer: fps {:g} is outside [1, 240]", s.fps));
  }
  if (!(s.hold_seconds >= 0 && s.hold_seconds <= 60)) {
    throw Error(fmt::format("RiskRenderer: hold_seconds {:g} is outside [0, 60]", s.hold_seconds));
  }
  if (!(s.ghost_sigma >= 0 && s.ghost_sigma <= 10) || s.ghost_axes < 0 ||
      s.summary_waypoints < 0 || s.trace_segments < 1 || !(s.risk_floor > 0 && s.risk_floor < 1)) {
    throw Error(fmt::format(
        "RiskRenderer: bad ghost, trace or figure settings (sigma {:g}, axes {}, summary waypoints "
        "{}, trace segments {}, risk floor {:g})",
        s.ghost_sigma, s.ghost_axes, s.summary_waypoints, s.trace_segments, s.risk_floor));
  }
  const CameraSpec camera = ParseCamera(s.camera, m);  // throws for an unknown camera
  (void)camera;

  data_.reset(mj_makeData(m));
  ghost_data_.reset(mj_makeData(m));
  if (!data_ || !ghost_data_) throw Error("RiskRenderer: mj_makeData failed");
  mju_copy(data_->qpos, robot.home_qpos().data(), m->nq);
  mju_copy(ghost_data_->qpos, robot.home_qpos().data(), m->nq);

  int arm_geoms = 0;
  for (int g = 0; g < m->ngeom; ++g) arm_geoms += robot.IsArmBody(m->geom_bodyid[g]);
  long max_geoms = 4 * m->ngeom + 1000;
  for (size_t p = 0; p < panels.size(); ++p) {
    const std::string where = fmt::format("RiskRenderer: plan {}: ", p + 1);
    const RiskPanel* plan = &panels[p];
    const Trajectory& traj = plan->trajectory;
    const int n = traj.size();
    if (n < 2 || !(traj.dt > 0)) {
      throw Error(fmt::format("{}needs at least 2 waypoints and dt > 0 (has {}, dt {:g})", where, n,
                              traj.dt));
    }
    for (int t = 0; t < n; ++t) {
      if (traj.q[t].size() != robot.dof()) {
        throw Error(fmt::format("{}waypoint {} has {} joints, not {}", where, t, traj.q[t].size(),
                                robot.dof()));
      }
    }
    if (traj.qd.size() != traj.q.size()) throw Error(where + "qd and q differ in length");
    auto check_size = [&](const char* field, size_t size, size_t expected) {
      if (size != 0 && size != expected) {
        throw Error(
            fmt::format("{}field '{}' has {} entries, expected {}", where, field, size, expected));
      }
    };
    check_size("covariance", plan->covariance.size(), n);
    check_size("risk", plan->risk.size(), n);
    check_size("bound", plan->bound.size(), n);
    check_size("segment_risk", plan->segment_risk.size(), n - 1);
    check_size("segment_bound", plan->segment_bound.size(), n - 1);

    auto panel = std::make_unique<PanelData>();
    panel->plan = *plan;
    panel->execution = plan->execution;
    panel->duration = traj.duration();
    panel->continuous = plan->segment_risk.size() == static_cast<size_t>(n - 1);

    // ghosts of every waypoint
    panel->ghosts.resize(n);
    for (int t = 0; t < n && !plan->covariance.empty(); ++t) {
      panel->ghosts[t] = MakeGhosts(checker, traj.q[t], plan->covariance[t], s.ghost_sigma, s.ghost_axes);
    }
    for (int t = 0; t < static_cast<int>(plan->risk.size()); ++t) {
      if (plan->risk[t] > plan->risk[panel->riskiest]) panel->riskiest = t;
    }

    // the nominal end-effector path, 8 samples per interval
    for (int k = 0; k <= 8 * (n - 1); ++k) {
      const double time = traj.duration() * k / (8.0 * (n - 1));
      panel->nominal_path.push_back(robot.EndEffectorPose(ghost_data_.get(), Sample(traj, time).q).translation());
    }

    // decimated execution traces
    if (const ExecutionResult* e = panel->execution) {
      if (!e->runs.empty() && !(e->trace_dt > 0)) {
        throw Error(fmt::format("{}execution trace_dt {:g} is not positive", where, e->trace_dt));
      }
      for (const ExecutionRun& run : e->runs) {
        const int points = static_cast<int>(run.end_effector_trace.size());
        const int stride = std::max(1, (points + s.trace_segments - 1) / s.trace_segments);
        std::vector<int> idx;
        for (int i = 0; i < points; i += stride) idx.push_back(i);
        if (points > 0 && idx.back() != points - 1) idx.push_back(points - 1);
        panel->trace_points.push_back(std::move(idx));
        panel->trace_duration = std::max(panel->trace_duration, e->trace_dt * std::max(0, points - 1));
        max_geoms += s.trace_segments + 4;
      }
    }

    // the risk figure
    auto fig = std::make_unique<mjvFigure>();
    mjv_defaultFigure(fig.get());
    fig->flg_legend = 0;  // drawn above the figure: mjr_figure's legend covers the lines
    fig->flg_extend = 0;
    fig->flg_selection = 1;
    fig->linewidth = 2.5f;
    fig->gridsize[0] = std::min(n, 6);
    const float figure_rgba[4] = {0.08f, 0.08f, 0.10f, 0.75f};
    const float pane_rgba[4] = {0.14f, 0.14f, 0.17f, 0.85f};
    std::copy(figure_rgba, figure_rgba + 4, fig->figurergba);
    std::copy(pane_rgba, pane_rgba + 4, fig->panergba);
    SetText(fig->title,
            panel->continuous ? "collision risk (bound: per segment)" : "collision risk");
    SetText(fig->xlabel, "waypoint");
    SetText(fig->xformat, "%.0f");  // printf formats: MuJoCo's own tick labels
    SetText(fig->yformat, s.log_risk ? "1e%.0f" : "%.3f");
    SetText(fig->minwidth, s.log_risk ? "1e-0" : "0.000");
    const float colors[3][3] = {{1.0f, 0.55f, 0.10f}, {0.30f, 0.85f, 1.0f}, {1.0f, 0.40f, 0.90f}};
    std::vector<std::pair<float, float>> lines[3];
    const std::string names[3] = {"waypoint", panel->continuous ? "segment" : "", "bound"};
    for (int t = 0; t < static_cast<int>(plan->risk.size()); ++t) lines[0].push_back({t, plan->risk[t]});
    if (panel->continuous) {
      for (int t = 0; t < n - 1; ++t) lines[1].push_back({t + 0.5f, plan->segment_risk[t]});
      for (int t = 0; t < static_cast<int>(plan->segment_bound.size()); ++t) {
        lines[2].push_back({t + 0.5f, plan->segment_bound[t]});
      }
    } else {
      for (int t = 0; t < static_cast<int>(plan->bound.size()); ++t) lines[2].push_back({t, plan->bound[t]});
    }
    // log10 values above the floor; the y range spans whole decades
    const double lo = std::log10(s.risk_floor);
    double vmin = 1e30, vmax = -1e30;
    for (auto& line : lines) {
      for (auto& point : line) {
        double y = point.second;
        if (s.log_risk) y = y > 0 ? std::max(lo, std::log10(y)) : lo;
        point.second = static_cast<float>(y);
        if (!s.log_risk || y > lo) vmin = std::min(vmin, y);
        vmax = std::max(vmax, y);
      }
    }
    fig->gridsize[1] = 5;
    if (s.log_risk) {
      vmin = vmin < 1e29 ? std::max(lo, std::floor(vmin) - 1) : lo;
      vmax = std::min(0.0, std::ceil(vmax));
      if (vmax <= vmin) vmax = std::min(0.0, vmin + 1), vmin = std::min(vmin, vmax - 1);
      // a tick at every decade, or every second one
      int decades = static_cast<int>(std::lround(vmax - vmin));
      if (decades > 6 && decades % 2) vmin -= 1, ++decades;
      fig->gridsize[1] = decades > 6 ? decades / 2 + 1 : decades + 1;
    } else {
      vmin = 0;
      vmax = vmax > 0 ? 1.1 * vmax : 1;
    }
    // x ticks on whole waypoints when the count allows
    for (int k = 6; k >= 3; --k) {
      if ((n - 1) % (k - 1) == 0) {
        fig->gridsize[0] = k;
        break;
      }
    }
    int line_id = 0;
    for (int l = 0; l < 3; ++l) {
      if (lines[l].empty()) continue;
      const int count = std::min<int>(lines[l].size(), mjMAXLINEPNT);
      fig->linepnt[line_id] = count;
      for (int i = 0; i < count; ++i) {
        fig->linedata[line_id][2 * i] = lines[l][i].first;
        fig->linedata[line_id][2 * i + 1] = lines[l][i].second;
      }
      std::copy(colors[l], colors[l] + 3, fig->linergb[line_id]);
      SetText(fig->linename[line_id], names[l]);
      ++line_id;
    }
    fig->range[0][0] = 0;
    fig->range[0][1] = n - 1;
    fig->range[1][0] = static_cast<float>(vmin);
    fig->range[1][1] = static_cast<float>(vmax);
    panel->figure = std::move(fig);

    const int summary_ghosts = (s.summary_waypoints + 1) * 2 * s.ghost_axes * arm_geoms;
    const int frame_ghosts = 2 * 2 * s.ghost_axes * arm_geoms;
    max_geoms += std::max(summary_ghosts, frame_ghosts) + panel->nominal_path.size() + arm_geoms;
    duration_ = std::max({duration_, panel->duration, panel->trace_duration});
    panels_.push_back(std::move(panel));
  }
  renderer_ = std::make_unique<Renderer>(m, s.width, s.height,
                                         static_cast<int>(std::min(max_geoms, 1000000L)), s.quality);
  renderer_->impl_->SetCamera(camera);
  spdlog::info("risk renderer: {} plan(s), {:.2f} s, {} frames at {}x{} {} fps, up to {} geoms",
               panels_.size(), duration_, frame_count(), s.width, s.height, s.fps, max_geoms);
}

RiskRenderer::~RiskRenderer() = default;

double RiskRenderer::duration() const { return duration_; }

int RiskRenderer::frame_count() const {
  return static_cast<int>(std::lround(duration_ * settings_.fps)) + 1 +
         static_cast<int>(std::lround(settings_.hold_seconds * settings_.fps));
}

Image RiskRenderer::Frame(int i) {
  if (i < 0 || i >= frame_count()) {
    throw Error(fmt::format("RiskRenderer::Frame: frame {} is outside [0, {})", i, frame_count()));
  }
  Draw(std::min(i / settings_.fps, duration_), false);
  return renderer_->impl_->Read();
}

Image RiskRenderer::Summary() {
  Draw(duration_, true);
  return renderer_->impl_->Read();
}

void RiskRenderer::Draw(double time, bool summary) {
  Renderer::Impl& r = *renderer_->impl_;
  const Robot& robot = checker_.robot();
  const mjModel* m = robot.model();
  const RiskVideoSettings& s = settings_;
  r.MakeCurrent();
  const int count = static_cast<int>(panels_.size());
  for (int p = 0; p < count; ++p) {
    PanelData& panel = *panels_[p];
    const Trajectory& traj = panel.plan.trajectory;
    const int n = traj.size();
    const double t = std::min(time, panel.duration);
    // current waypoint: the riskiest in the summary
    const int current = summary ? panel.riskiest : static_cast<int>(std::lround(t / traj.dt));
    const mjrRect viewport = {p * r.width / count, 0, (p + 1) * r.width / count - p * r.width / count,
                              r.height};

    // the nominal arm
    robot.SetArm(data_.get(), summary ? traj.q[current] : Sample(traj, t).q);
    mj_kinematics(m, data_.get());
    mj_comPos(m, data_.get());
    mj_camlight(m, data_.get());
    mjv_updateScene(m, data_.get(), &r.option, nullptr, &r.camera, mjCAT_ALL, &r.scene);
    mjvScene* scn = &r.scene;

    // the nominal arm in a neutral color (red means collision here), the rest of the robot grey
    for (int g = 0; g < scn->ngeom; ++g) {
      mjvGeom& geom = scn->geoms[g];
      if (geom.objtype != mjOBJ_GEOM || geom.category != mjCAT_DYNAMIC) continue;
      if (robot.IsArmBody(m->geom_bodyid[geom.objid])) {
        std::copy(kNominalArm, kNominalArm + 3, geom.rgba);
      } else {
        const float grey = 0.3f * geom.rgba[0] + 0.59f * geom.rgba[1] + 0.11f * geom.rgba[2];
        geom.rgba[0] = geom.rgba[1] = geom.rgba[2] = 0.25f + 0.6f * grey;
      }
    }

    // ghosts: the two waypoints around now, cross-faded; a spread of waypoints in the summary
    std::vector<std::pair<int, double>> waypoints;  // (waypoint, opacity)
    if (summary) {
      const int k = std::min(n, s.summary_waypoints);
      for (int j = 0; j < k; ++j) waypoints.push_back({k == 1 ? current : j * (n - 1) / (k - 1), 0.6});
      bool has_current = false;
      for (auto& [w, a] : waypoints) has_current |= w == current;
      if (!has_current && k > 0) waypoints.push_back({current, 0.6});
    } else {
      const double u = std::min(t / traj.dt, n - 1.0);
      const int below = std::min(static_cast<int>(std::floor(u)), n - 1);
      const double f = u - below;
      if (1 - f > 0.02) waypoints.push_back({below, 1 - f});
      if (f > 0.02 && below + 1 < n) waypoints.push_back({below + 1, f});
    }
    for (auto [w, opacity] : waypoints) {
      for (const Ghost& ghost : panel.ghosts[w]) {
        robot.SetArm(ghost_data_.get(), ghost.q);
        mj_kinematics(m, ghost_data_.get());
        const int first = scn->ngeom;
        mjv_addGeoms(m, ghost_data_.get(), &r.option, nullptr, mjCAT_DYNAMIC, scn);
        // keep the planning arm's geoms, tinted
        int kept = first;
        for (int g = first; g < scn->ngeom; ++g) {
          const mjvGeom& geom = scn->geoms[g];
          if (geom.objtype != mjOBJ_GEOM || !robot.IsArmBody(m->geom_bodyid[geom.objid])) continue;
          mjvGeom& out = scn->geoms[kept++];
          out = geom;
          const float* rgba = ghost.colliding ? kGhostHit : kGhostFree;
          std::copy(rgba, rgba + 4, out.rgba);
          out.rgba[3] = static_cast<float>(rgba[3] * opacity);
          out.transparent = 1;
          out.segid = -1;
          out.emission = ghost.colliding ? 0.3f : 0.1f;
        }
        scn->ngeom = kept;
      }
    }

    // the nominal end-effector path
    for (size_t k = 1; k < panel.nominal_path.size(); ++k) {
      AddLine(scn, panel.nominal_path[k - 1], panel.nominal_path[k], 3, kNominalPath);
    }

    // execution traces up to now, colliding runs in red, their first contact marked
    int collided = 0, runs = 0;
    if (const ExecutionResult* e = panel.execution) {
      const double dt = e->trace_dt;
      for (size_t i = 0; i < e->runs.size(); ++i) {
        const ExecutionRun& run = e->runs[i];
        const auto& trace = run.end_effector_trace;
        const std::vector<int>& idx = panel.trace_points[i];
        if (idx.empty()) continue;
        ++runs;
        const int now = summary ? static_cast<int>(trace.size()) - 1
                                : std::min<int>(trace.size() - 1, static_cast<int>(std::floor(time / dt + 1e-9)));
        const float* rgba = run.collided ? kTraceHit : kTraceFree;
        int last = idx[0];
        for (size_t k = 1; k < idx.size() && idx[k] <= now; ++k) {
          AddLine(scn, trace[idx[k - 1]], trace[idx[k]], run.collided ? 2 : 1.5, rgba);
          last = idx[k];
        }
        if (now > last) AddLine(scn, trace[last], trace[now], run.collided ? 2 : 1.5, rgba);
        if (run.collided && run.first_collision_time >= 0 && (summary || time >= run.first_collision_time)) {
          ++collided;
          const int at = std::clamp<int>(std::lround(run.first_collision_time / dt), 0, trace.size() - 1);
          AddSphere(scn, trace[at], 0.03, kCollisionMark);
        }
      }
    }
    mjr_render(viewport, scn, &r.con);

    // the risk figure, bottom right
    if (!panel.plan.risk.empty() || !panel.plan.bound.empty()) {
      const int fw = static_cast<int>(viewport.width * (count == 1 ? 0.36 : 0.62));
      const int fh = static_cast<int>(viewport.height * 0.34);
      panel.figure->selection = summary ? current : static_cast<float>(t / traj.dt);
      const mjrRect rect = {viewport.left + viewport.width - fw - 8, viewport.bottom + 8, fw, fh};
      mjr_figure(rect, panel.figure.get(), &r.con);
      // legend: one label per line in its color, in a strip above the figure
      const mjvFigure& fig = *panel.figure;
      int lines = 0;
      while (lines < mjMAXLINE && fig.linepnt[lines] > 0) ++lines;
      const int strip = r.con.charHeight + 8;
      for (int l = 0; l < lines; ++l) {
        const mjrRect label = {rect.left + l * fw / lines, rect.bottom + rect.height,
                               (l + 1) * fw / lines - l * fw / lines, strip};
        mjr_label(label, mjFONT_NORMAL, fig.linename[l], fig.figurergba[0], fig.figurergba[1],
                  fig.figurergba[2], fig.figurergba[3], fig.linergb[l][0], fig.linergb[l][1],
                  fig.linergb[l][2], &r.con);
      }
    }

    // text: planner, time, waypoint, risk, bound, executions
    const RiskPanel& plan = panel.plan;
    std::string labels = "planner\n", values = plan.planner.empty() ? "?\n" : plan.planner + "\n";
    if (summary) {
      labels += "duration\nwaypoints\n";
      values += fmt::format("{:.2f} s\n{}\n", panel.duration, n);
      labels += "riskiest waypoint\n";
      values += fmt::format("{}\n", current);
    } else {
      labels += "time\nwaypoint\n";
      values += fmt::format("{:.2f} s\n{} / {}\n", t, current, n - 1);
    }
    if (!plan.risk.empty()) {
      labels += "waypoint risk\n";
      values += fmt::format("{:.2e}\n", plan.risk[current]);
    }
    if (panel.continuous) {
      // the segment being traversed (the riskiest waypoint's next one in the summary)
      const int segment = std::min(n - 2, summary ? current : static_cast<int>(std::floor(t / traj.dt)));
      labels += "segment risk\n";
      values += fmt::format("{:.2e}\n", plan.segment_risk[segment]);
      if (!plan.segment_bound.empty()) {
        labels += "segment bound\n";
        values += fmt::format("{:.2e}\n", plan.segment_bound[segment]);
      }
    } else if (!plan.bound.empty()) {
      labels += "waypoint bound\n";
      values += fmt::format("{:.2e}\n", plan.bound[current]);
    }
    if (plan.chance > 0 || !plan.risk.empty()) {
      labels += "total risk / chance\n";
      values += fmt::format("{:.3f} / {:.3f}\n", plan.total_risk, plan.chance);
    }
    if (panel.execution) {
      labels += "runs collided\n";
      values += fmt::format("{} / {}\n", collided, runs);
    }
    labels.pop_back();
    values.pop_back();
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, labels.c_str(), values.c_str(), &r.con);
  }
  // the split-screen divider
  if (count == 2) mjr_rectangle({r.width / 2 - 1, 0, 2, r.height}, 0.9f, 0.9f, 0.9f, 1);
}

// --- output ---------------------------------------------------------------------------------

RenderOutput RenderOutput::FromPath(const std::string& path) {
  if (path.empty()) throw Error("--out: empty output path");
  RenderOutput out;
  auto ends_with = [&](const std::string& suffix) {
    return path.size() >= suffix.size() && path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends_with("/") || IsDirectory(path)) {
    std::string dir = path;
    while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
    out.kind = Kind::kPngFolder;
    out.video = dir + "/frame_%05d.png";
    out.summary = dir + ".png";
    return out;
  }
  if (ends_with(".mp4")) {
    out.kind = Kind::kMp4;
    out.video = path;
    out.summary = path.substr(0, path.size() - 4) + ".png";
    return out;
  }
  if (ends_with(".png")) {
    const size_t pct = path.find('%');
    const size_t d = path.find('d', pct == std::string::npos ? 0 : pct);
    bool ok = pct != std::string::npos && d != std::string::npos &&
              path.find('%', pct + 1) == std::string::npos && d < path.size() - 4;
    for (size_t i = pct + 1; ok && i < d; ++i) ok = std::isdigit(static_cast<unsigned char>(path[i]));
    if (ok && d > pct + 1) ok = std::stoi(path.substr(pct + 1, d - pct - 1)) <= 12;
    if (!ok || path.find('/', pct) != std::string::npos) {
      throw Error("--out: '" + path + "' is not a frame pattern like renders/NAME_%05d.png (one "
                  "%d in the file name); give a .mp4 file, a folder/ or a pattern");
    }
    out.kind = Kind::kPngPattern;
    out.video = path;
    out.summary = path.substr(0, pct) + "summary" + path.substr(d + 1);
    return out;
  }
  throw Error("--out: '" + path + "' is not a .mp4 file, a folder/ or a .png frame pattern "
              "(renders/NAME_%05d.png)");
}

std::string RenderOutput::FramePath(int i) const {
  if (kind == Kind::kMp4) throw Error("RenderOutput::FramePath: an MP4 has no frame files");
  const size_t pct = video.find('%');
  const size_t d = video.find('d', pct);
  const int width = d > pct + 1 ? std::stoi(video.substr(pct + 1, d - pct - 1)) : 0;
  return video.substr(0, pct) + fmt::format("{:0{}d}", i, width) + video.substr(d + 1);
}

void WriteRiskVideo(RiskRenderer& renderer, const RenderOutput& output,
                    const RenderProgress& progress) {
  const RiskVideoSettings& s = renderer.settings();
  const int frames = renderer.frame_count();
  Cleanup cleanup;
  // everything is checked before the first frame is rendered
  if (output.kind == RenderOutput::Kind::kMp4 && (s.width % 2 || s.height % 2)) {
    throw Error(fmt::format(
        "WriteRiskVideo: an MP4 (H.264, yuv420p) needs an even width and height, not {}x{}",
        s.width, s.height));
  }
  CheckWritable(output.summary);
  if (output.kind == RenderOutput::Kind::kPngFolder) {
    const std::string dir = Dirname(output.video);
    if (!IsDirectory(dir)) {
      if (::mkdir(dir.c_str(), 0755) != 0) {
        throw Error("cannot write '" + dir + "/': " + std::strerror(errno));
      }
      cleanup.Add(dir);
    }
  }
  const std::string first = output.kind == RenderOutput::Kind::kMp4 ? output.video : output.FramePath(0);
  CheckWritable(first);

  const auto start = std::chrono::steady_clock::now();
  std::vector<std::pair<std::string, std::string>> renames;  // temporary -> final
  if (output.kind == RenderOutput::Kind::kMp4) {
    const std::string tmp = TempPath(output.video);
    cleanup.Add(tmp);
    FfmpegWriter writer(tmp, output.video, s.width, s.height, s.fps);
    for (int i = 0; i < frames; ++i) {
      writer.Write(renderer.Frame(i));
      if (progress) progress(i + 1, frames);
    }
    writer.Finish();
    renames.push_back({tmp, output.video});
  } else {
    for (int i = 0; i < frames; ++i) {
      const std::string path = output.FramePath(i);
      const std::string tmp = TempPath(path);
      cleanup.Add(tmp);
      WritePngDirect(renderer.Frame(i), tmp, path);
      renames.push_back({tmp, path});
      if (progress) progress(i + 1, frames);
    }
  }
  const std::string summary_tmp = TempPath(output.summary);
  cleanup.Add(summary_tmp);
  WritePngDirect(renderer.Summary(), summary_tmp, output.summary);
  renames.insert(renames.begin(), {summary_tmp, output.summary});

  // commit: the summary first, then the video (or frames). A failed rename leaves the files
  // already renamed (each complete; removing them would lose the previous versions too) and
  // removes the remaining temporaries
  for (const auto& [tmp, path] : renames) Rename(tmp, path);
  cleanup.Release();
  spdlog::info("wrote {} ({} frames) and {} in {:.1f} s", output.video, frames, output.summary,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

}  // namespace pchekov
