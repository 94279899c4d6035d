// Off-screen rendering (OSMesa + MuJoCo's renderer): frames, risk videos and summary stills of
// plans and their executions. No display and no GPU are needed.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pchekov/collision.h"
#include "pchekov/executor.h"
#include "pchekov/path.h"

namespace pchekov {

// An 8-bit RGB image, rows from top to bottom.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<unsigned char> rgb;  // (height x width x 3)

  const unsigned char* Pixel(int x, int y) const { return rgb.data() + 3 * (y * width + x); }
};

// Writes `image` as a PNG through a temporary file in the same folder and a rename. Throws
// pchekov::Error naming the path when it cannot be written (nothing is left behind).
void WritePng(const Image& image, const std::string& path);
// Reads an 8-bit PNG as RGB. Throws pchekov::Error naming the path when it cannot.
Image ReadPng(const std::string& path);

// Largest width or height (pixels) a Renderer accepts.
inline constexpr int kMaxRenderSize = 4096;

// A camera: one of the scene's <camera>s by name, or a free camera orbiting `lookat`.
struct CameraSpec {
  std::string name;                             // scene camera; empty for the free camera
  Eigen::Vector3d lookat = Eigen::Vector3d::Zero();  // free camera target (m, world)
  double distance = 2.5;                        // free camera distance from lookat (m)
  double azimuth = -140;                        // free camera azimuth (deg)
  double elevation = -25;                       // free camera elevation (deg)
};

// Parses a camera option: a scene camera name ("workspace"), or a free camera
// "lookat=x,y,z;distance=d;azimuth=a;elevation=e" where omitted keys take the model's defaults
// (statistic center, 1.5 x extent, <visual><global azimuth elevation>). Throws pchekov::Error for
// an unknown camera name (listing the scene's cameras), an unknown key or a bad number.
CameraSpec ParseCamera(const std::string& text, const mjModel* model);

// Rendering quality, applied to the renderer's copy of the model (<visual><quality>). Software
// rendering is bound by vertices: halving the slices of the builtin geoms (capsules, spheres)
// roughly halves the cost of a frame full of ghost arms.
struct RenderQuality {
  int slices = 0;    // slices of builtin geoms (0: the model's; MuJoCo's default is 28)
  int stacks = 0;    // stacks of builtin geoms (0: the model's; default 16)
  int samples = -1;  // multisamples per pixel (-1: the model's offsamples; default 4)
};

// An OSMesa context with MuJoCo's rendering context, abstract scene and options, made once and
// reused for every frame. The context is made current on the calling thread by every call: use
// one Renderer per thread (several on one thread are fine). Any width and height in
// [1, kMaxRenderSize] is accepted: the renderer works on a copy of the model whose off-screen
// buffer (<visual><global offwidth offheight>) is set to exactly that size. Move-only.
class Renderer {
 public:
  // Throws pchekov::Error for a size outside [1, kMaxRenderSize], max_geoms < 1, quality values
  // outside [3, 100] slices or stacks or [0, 16] samples, or when OSMesa or MuJoCo cannot make
  // the context. `model` must outlive the renderer.
  Renderer(const mjModel* model, int width, int height, int max_geoms = 2000,
           RenderQuality quality = {});
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  int width() const;
  int height() const;
  const mjModel* model() const;  // the caller's model

  // Renders the state in d (positions; runs mj_kinematics, mj_comPos and mj_camlight on d)
  // from `camera`. Throws pchekov::Error for an unknown scene camera.
  Image Render(mjData* d, const CameraSpec& camera);

  struct Impl;

 private:
  friend class RiskRenderer;
  std::unique_ptr<Impl> impl_;
};

// What a risk video shows and how.
struct RiskVideoSettings {
  int width = 1280;                // frame width (pixels; even for MP4)
  int height = 720;                // frame height (pixels; even for MP4)
  double fps = 30;                 // frames per second of plan time (1..240)
  std::string camera = "workspace";  // ParseCamera() text
  double hold_seconds = 1.0;       // extra still frames at the end (s)
  double ghost_sigma = 2.0;        // ghost offset from the mean along each principal axis (std)
  int ghost_axes = 2;              // principal axes of each covariance with ghosts (+- each);
                                   // a frame between waypoints cross-fades their ghosts
  int summary_waypoints = 8;       // waypoints whose ghosts the still summary shows (at most)
  int trace_segments = 150;        // segments per execution trace (traces are decimated)
  bool log_risk = true;            // risk figure in log10 (else linear)
  double risk_floor = 1e-6;        // smallest risk the log figure shows
  RenderQuality quality = {16, 8, -1};  // coarser capsules than MuJoCo's default: 2.5x faster
};

// One plan to show: its trajectory, what the risk estimate said about it, and its executions.
// The risk fields may be empty (a plan without an assessment).
struct RiskPanel {
  std::string planner;                      // the label shown ("chekov", "p-chekov"; empty: "?")
  Trajectory trajectory;
  std::vector<Eigen::MatrixXd> covariance;  // (T) joint-position covariances
  std::vector<double> risk;                 // (T) waypoint risks
  std::vector<double> bound;                // (T) waypoint bounds (discrete mode)
  std::vector<double> segment_risk;         // (T - 1) segment risks (continuous mode)
  std::vector<double> segment_bound;        // (T - 1) segment bounds (continuous mode)
  double total_risk = 0;
  double chance = 0;                        // Delta the risk was assessed against
  const ExecutionResult* execution = nullptr;  // its executions, or null; must outlive the renderer
};

// A ghost arm: a configuration drawn from a waypoint's distribution.
struct Ghost {
  Eigen::VectorXd q;       // (dof) arm configuration (rad)
  bool colliding = false;  // c(q)
};

// Ghost configurations of one waypoint: the mean +- sigma sqrt(lambda_i) v_i along the `axes`
// principal axes (largest eigenvalues lambda_i, eigenvectors v_i) of the joint-position
// covariance (dof x dof), clamped to the joint limits, with c(q) from `checker`. Axes with zero
// variance give no ghosts.
std::vector<Ghost> MakeGhosts(const CollisionChecker& checker, const Eigen::VectorXd& mean,
                              const Eigen::MatrixXd& covariance, double sigma, int axes);

// Renders risk videos and stills of one plan, or of two side by side (split screen, e.g.
// deterministic Chekov beside p-Chekov). The checker (and its Robot) and the panels' executions
// must outlive the renderer; each plan must have been made for the checker's scene.
class RiskRenderer {
 public:
  // Throws pchekov::Error for no or more than 2 panels, a plan with fewer than 2 waypoints,
  // covariance / risk / bound vectors of the wrong size, bad settings (size, fps, camera), or
  // when the renderer cannot be made.
  RiskRenderer(const CollisionChecker& checker, std::vector<RiskPanel> panels,
               RiskVideoSettings settings = {});
  ~RiskRenderer();

  // Number of video frames: round(duration fps) + 1 + round(hold_seconds fps), where duration
  // is the longest plan (or execution trace).
  int frame_count() const;
  double duration() const;  // (s)

  // Frame `i` (0 <= i < frame_count()) of the risk video at time i / fps.
  Image Frame(int i);
  // The still summary: every waypoint's risk, ghosts of up to summary_waypoints waypoints (the
  // riskiest included), the nominal arm at the riskiest waypoint, all traces.
  Image Summary();

  const RiskVideoSettings& settings() const { return settings_; }

 private:
  struct PanelData;
  void Draw(double time, bool summary);

  const CollisionChecker& checker_;
  RiskVideoSettings settings_;
  std::vector<std::unique_ptr<PanelData>> panels_;
  std::unique_ptr<Renderer> renderer_;
  DataPtr data_, ghost_data_;
  double duration_ = 0;
};

// Where and how a risk video is written, from an output path: "NAME.mp4" (H.264 through the
// ffmpeg program), "DIR/" or an existing folder (PNG frames DIR/frame_00000.png ...), or a
// pattern "DIR/NAME_%05d.png" (one %d conversion, optional zero-padded width). The still summary
// goes beside it: NAME.png, DIR.png, or the pattern with the conversion replaced by "summary".
struct RenderOutput {
  enum class Kind { kMp4, kPngFolder, kPngPattern };
  Kind kind = Kind::kMp4;
  std::string video;    // the MP4 file, the frame folder, or the pattern
  std::string summary;  // the still summary PNG

  // Throws pchekov::Error for an unsupported extension or a malformed pattern.
  static RenderOutput FromPath(const std::string& path);
  // The PNG file of frame i (PNG kinds only).
  std::string FramePath(int i) const;
};

// Called after each written frame with (frames written, frame count).
using RenderProgress = std::function<void(int, int)>;

// Writes the risk video and the still summary of `renderer` to `output`, atomically: every file
// is written under a temporary name in its target folder and renamed when complete; on any
// error every file this call made is removed and pchekov::Error is thrown (an unwritable folder
// is reported before any frame is rendered). MP4 needs even frame sizes and the ffmpeg program
// (its exit status is checked).
void WriteRiskVideo(RiskRenderer& renderer, const RenderOutput& output,
                    const RenderProgress& progress = {});

}  // namespace pchekov
