// vkvol-preview: a window that renders the first image of a job file with the runner's own core
// (the job, the compiler, the engine and the render request of vkvol-runner), live. The mouse
// orbits (left), pans (right or shift-left) and zooms (wheel); keys change the step count
// (+/-), the density ([/]), play or pause time (space), take a screenshot (s) and quit (Esc
// or q). The technique (t) and the features (j, o, h, n) choose the shader: the window reports
// those keys, and the pipeline's `vkvol preview` builds the scene again with them. While the
// camera moves, a frame slower than kInteractiveMs is rendered at a lower resolution, and the
// full one follows when it stops.
//
// `vkvol preview` drives it over stdin, one JSON object a line: {"cmd": "reload", "job": PATH}
// (a scene or shader saved), {"cmd": "error", "message": M} (a scene that does not load: shown,
// the last good frame stays), {"cmd": "frames", "count": N} (render N frames now), {"cmd":
// "resize", "width": W, "height": H}, {"cmd": "iconify"} and {"cmd": "restore"} (minimise the
// window and bring it back), {"cmd": "screenshot"}, {"cmd": "quit"}, and what the mouse
// and keys do, for scripts: {"cmd": "orbit" | "pan", "dx": PIXELS, "dy": PIXELS}, {"cmd":
// "zoom", "steps": N}, {"cmd": "key", "key": K} (K one of = - [ ] space s q t j o h n). It
// reports on stdout as JSON lines (events.hpp): window, swapchain, frame, frames_done, reloaded,
// screenshot, key, error, iconified, restored, quit (docs/preview.md). An error is drawn over the
// last good frame until a reload succeeds. A minimised window renders nothing and lets its
// swapchain go; it is made again on restore.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <GLFW/glfw3.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "engine.hpp"
#include "events.hpp"
#include "image_io.hpp"
#include "job_inputs.hpp"
#include "permutations.hpp"
#include "presenter.hpp"
#include "render_request.hpp"
#include "vec3.hpp"

namespace vkvol::preview {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// A frame slower than this while the camera moves is rendered at half the resolution (and a
// quarter, if that is still slower).
constexpr double kInteractiveMs = 40.0;

int fail(const std::string& message, int code) {
  std::fprintf(stderr, "vkvol-preview: error: %s\n", message.c_str());
  emit({{"event", "error"}, {"message", message}, {"fatal", true}});
  return code;
}

// What is on screen: the job's first image, its compiled pipeline on an engine of its own.
struct Scene {
  Job job;
  std::unique_ptr<Engine> engine;
  PipelineHandle pipeline = 0;
  std::string shader_hash;  // of the image's permutation, as the runner's EXR records it
};

Result<Scene> load_scene(const std::filesystem::path& job_path, const EngineOptions& options) {
  auto job = load_job(job_path);
  if (!job) return job.error();
  if (job.value().images.empty()) return input_error(job_path.string() + ": the job has no image");
  job.value().images.resize(1);
  auto permutations = compile_permutations(job.value(), options.cache_dir);
  if (!permutations) return permutations.error();
  auto inputs = load_job_inputs(job.value(), options.cache_dir);
  if (!inputs) return inputs.error();
  auto engine = create_vulkan_engine(options);
  if (!engine) return engine.error();
  if (Status ok = create_pipelines(*engine.value(), permutations.value()); !ok) return ok.error();
  if (Status ok = upload_job_inputs(*engine.value(), job.value(), inputs.value()); !ok) {
    return ok.error();
  }
  Scene scene{std::move(job).value(), std::move(engine).value(), 0, {}};
  const Permutation& permutation = permutations.value().at(permutation_key(scene.job.images[0]));
  scene.pipeline = permutation.pipeline;
  scene.shader_hash = permutation.hash;
  return scene;
}

// The lines read from stdin, handed to the window's loop. The reader thread shares its state
// with the loop (it may outlive the Commands, until the process ends) and wakes the loop only
// while GLFW is open. When stdin is a pipe or socket its end means the driving process went
// away, and the window quits; the end of a file, /dev/null or a terminal means nothing.
class Commands {
 public:
  Commands() : state_(std::make_shared<State>()) {
    struct stat info {};
    const bool driven =
        ::fstat(STDIN_FILENO, &info) == 0 && (S_ISFIFO(info.st_mode) || S_ISSOCK(info.st_mode));
    std::thread([state = state_, driven] {
      std::string line;
      while (std::getline(std::cin, line)) state->push(line);
      if (driven) state->push(R"({"cmd": "quit", "why": "stdin closed"})");
    }).detach();
  }
  ~Commands() {
    std::lock_guard lock(state_->mutex);
    state_->open = false;
  }

  std::optional<std::string> pop() {
    std::lock_guard lock(state_->mutex);
    if (state_->lines.empty()) return std::nullopt;
    std::string line = std::move(state_->lines.front());
    state_->lines.pop_front();
    return line;
  }

 private:
  struct State {
    std::mutex mutex;
    std::deque<std::string> lines;
    std::atomic<bool> open{true};

    void push(std::string line) {
      std::lock_guard lock(mutex);
      lines.push_back(std::move(line));
      if (open) glfwPostEmptyEvent();  // under the lock: open cannot turn false meanwhile
    }
  };
  std::shared_ptr<State> state_;
};

// Rotates `v` about the unit axis `k` by `angle` (Rodrigues' formula).
Vec3 rotate(const Vec3& v, const Vec3& k, double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  return add(add(scale(v, c), scale(cross(k, v), s)), scale(k, dot(k, v) * (1 - c)));
}

// The mouse's camera moves, in the scene's units and the camera's own axes.
struct CameraControl {
  static void orbit(CameraSpec& camera, double dx, double dy) {
    const Vec3 up = normalize(camera.up);
    Vec3 offset = sub(camera.eye, camera.target);
    offset = rotate(offset, up, -dx * 0.01);
    const Vec3 right = normalize(cross(up, offset));
    const Vec3 pitched = rotate(offset, right, -dy * 0.01);
    // Not over the pole: the view would flip about the up vector.
    if (std::abs(dot(normalize(pitched), up)) < 0.995) offset = pitched;
    camera.eye = add(camera.target, offset);
  }
  static void pan(CameraSpec& camera, double dx, double dy, double pixels) {
    const Vec3 offset = sub(camera.eye, camera.target);
    const double distance = length(offset);
    const Vec3 forward = normalize(scale(offset, -1));
    const Vec3 right = normalize(cross(forward, camera.up));
    const Vec3 up = cross(right, forward);
    const double per_pixel =
        2 * distance * std::tan(camera.fov_y_deg * 3.14159265358979323846 / 360) / pixels;
    const Vec3 move = add(scale(right, -dx * per_pixel), scale(up, dy * per_pixel));
    camera.eye = add(camera.eye, move);
    camera.target = add(camera.target, move);
  }
  static void zoom(CameraSpec& camera, double steps) {
    const Vec3 offset = sub(camera.eye, camera.target);
    camera.eye = add(camera.target, scale(offset, std::pow(0.9, steps)));
  }
};

class Viewer {
 public:
  Viewer(GLFWwindow* window, Presenter& presenter, Scene scene, EngineOptions options,
         std::filesystem::path screenshots)
      : window_(window),
        presenter_(presenter),
        scene_(std::move(scene)),
        options_(options),
        screenshots_(std::move(screenshots)) {
    glfwSetWindowUserPointer(window_, this);
    glfwSetScrollCallback(window_, [](GLFWwindow* w, double, double y) { self(w)->zoom(y); });
    glfwSetKeyCallback(window_, [](GLFWwindow* w, int key, int, int action, int) {
      if (action != GLFW_RELEASE) self(w)->key(key);
    });
    glfwSetMouseButtonCallback(
        window_, [](GLFWwindow* w, int which, int action, int) { self(w)->button(which, action); });
    glfwSetCursorPosCallback(window_,
                             [](GLFWwindow* w, double x, double y) { self(w)->cursor(x, y); });
    glfwSetWindowIconifyCallback(window_,
                                 [](GLFWwindow* w, int iconified) { self(w)->iconify(iconified); });
  }

  int run(std::uint64_t frame_limit) {
    auto last_title = Clock::now() - std::chrono::seconds(1);
    while (!glfwWindowShouldClose(window_) && !quit_) {
      if ((dirty_ || playing_ || forced_ > 0) && !iconified_) {
        glfwPollEvents();
      } else {
        glfwWaitEventsTimeout(0.25);
      }
      read_commands();
      if (!failure_.empty()) return fail(failure_, 3);
      if (quit_) break;
      if (iconified_) continue;  // nothing to show: frames asked for wait for the restore
      const bool moving = Clock::now() - last_move_ < std::chrono::milliseconds(150);
      if (playing_) {
        const double now = glfwGetTime();
        scene_.job.images[0].volume.time += now - played_at_;
        played_at_ = now;
        dirty_ = true;
      }
      if (dirty_ || forced_ > 0 || (!moving && reduced_)) {
        if (Status ok = render_and_show(moving); !ok) return fail(ok.error().message, 3);
        if (forced_ > 0 && --forced_ == 0) emit({{"event", "frames_done"}, {"frames", frames_}});
        if (frame_limit > 0 && frames_ >= frame_limit) break;
      }
      if (Clock::now() - last_title > std::chrono::milliseconds(250)) {
        update_title();
        last_title = Clock::now();
      }
    }
    emit({{"event", "quit"},
          {"frames", frames_},
          {"swapchains", presenter_.swapchains()},
          {"validation_messages", validation_messages()}});
    return validation_messages() > 0 ? 4 : 0;
  }

  std::uint32_t validation_messages() const {
    return presenter_.validation_messages() + scene_.engine->validation_messages() +
           retired_messages_;
  }

 private:
  static Viewer* self(GLFWwindow* w) { return static_cast<Viewer*>(glfwGetWindowUserPointer(w)); }

  ImageJob& image() { return scene_.job.images[0]; }

  void zoom(double steps) {
    CameraControl::zoom(image().camera, steps);
    moved();
  }

  // Called from GLFW's callback: a Vulkan error is kept for the loop, not thrown through GLFW.
  void iconify(bool iconified) {
    iconified_ = iconified;
    if (iconified) {
      if (Status ok = presenter_.release(); !ok) failure_ = ok.error().message;
    } else {
      dirty_ = true;
      played_at_ = glfwGetTime();  // time does not run on while nothing is shown
    }
    emit({{"event", iconified ? "iconified" : "restored"}});
  }

  void moved() {
    dirty_ = true;
    last_move_ = Clock::now();
  }

  void key(int key) {
    RenderSpec& render = image().render;
    switch (key) {
      case GLFW_KEY_ESCAPE:
      case GLFW_KEY_Q:
        quit_ = true;
        return;
      case GLFW_KEY_EQUAL:
      case GLFW_KEY_KP_ADD:
        render.steps = std::min<std::uint32_t>(render.steps * 2, VKVOL_MAX_STEPS);
        break;
      case GLFW_KEY_MINUS:
      case GLFW_KEY_KP_SUBTRACT:
        render.steps = std::max<std::uint32_t>(render.steps / 2, 1);
        break;
      case GLFW_KEY_RIGHT_BRACKET:
        image().volume.density *= 1.25;
        break;
      case GLFW_KEY_LEFT_BRACKET:
        image().volume.density /= 1.25;
        break;
      case GLFW_KEY_SPACE:
        playing_ = !playing_;
        played_at_ = glfwGetTime();
        break;
      case GLFW_KEY_S:
        take_screenshot();
        return;
      case GLFW_KEY_T:
      case GLFW_KEY_J:
      case GLFW_KEY_O:
      case GLFW_KEY_H:
      case GLFW_KEY_N:
        // The technique and the features choose the shader: the scene is built again with
        // them by `vkvol preview`, which then reloads the window.
        emit(
            {{"event", "key"}, {"key", std::string(1, static_cast<char>(key - GLFW_KEY_A + 'a'))}});
        return;
      default:
        return;
    }
    dirty_ = true;
  }

  // A key as a script names it: the character it types ("=", "-", "[", "]", " ", "s", "q").
  static int key_code(const std::string& name) {
    if (name.size() != 1) return GLFW_KEY_UNKNOWN;
    switch (name[0]) {
      case '=':
        return GLFW_KEY_EQUAL;
      case '-':
        return GLFW_KEY_MINUS;
      case '[':
        return GLFW_KEY_LEFT_BRACKET;
      case ']':
        return GLFW_KEY_RIGHT_BRACKET;
      case ' ':
        return GLFW_KEY_SPACE;
      case 's':
        return GLFW_KEY_S;
      case 't':
        return GLFW_KEY_T;
      case 'j':
        return GLFW_KEY_J;
      case 'o':
        return GLFW_KEY_O;
      case 'h':
        return GLFW_KEY_H;
      case 'n':
        return GLFW_KEY_N;
      case 'q':
        return GLFW_KEY_Q;
      default:
        return GLFW_KEY_UNKNOWN;
    }
  }

  // Mouse input from GLFW's callbacks, each event as it came (a press, a drag and a release
  // between two turns of the loop are all seen): a button records where the drag starts, each
  // move while one is down orbits or pans by the distance since the last.
  void button(int which, int action) {
    if (which == GLFW_MOUSE_BUTTON_LEFT) left_down_ = action == GLFW_PRESS;
    if (which == GLFW_MOUSE_BUTTON_RIGHT) right_down_ = action == GLFW_PRESS;
    glfwGetCursorPos(window_, &mouse_x_, &mouse_y_);
  }

  void cursor(double x, double y) {
    const double dx = x - mouse_x_;
    const double dy = y - mouse_y_;
    mouse_x_ = x;
    mouse_y_ = y;
    if (!(left_down_ || right_down_) || (dx == 0 && dy == 0)) return;
    const bool shift = glfwGetKey(window_, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS ||
                       glfwGetKey(window_, GLFW_KEY_RIGHT_SHIFT) == GLFW_PRESS;
    if (right_down_ || shift) {
      CameraControl::pan(image().camera, dx, dy, std::max<std::uint32_t>(1, presenter_.height()));
    } else {
      CameraControl::orbit(image().camera, dx, dy);
    }
    moved();
  }

  void read_commands() {
    while (auto line = commands_.pop()) {
      json command = json::parse(*line, nullptr, false);
      const std::string cmd = command.is_object() ? command.value("cmd", "") : "";
      if (cmd == "quit") {
        quit_ = true;
      } else if (cmd == "frames") {
        forced_ = std::max<std::int64_t>(1, command.value("count", 1));
      } else if (cmd == "resize") {
        glfwSetWindowSize(window_, command.value("width", 512), command.value("height", 512));
      } else if (cmd == "iconify") {
        glfwIconifyWindow(window_);
      } else if (cmd == "restore") {
        glfwRestoreWindow(window_);
      } else if (cmd == "reload") {
        reload(command.value("job", ""));
      } else if (cmd == "orbit" || cmd == "pan") {
        const double dx = command.value("dx", 0.0);
        const double dy = command.value("dy", 0.0);
        if (cmd == "orbit") {
          CameraControl::orbit(image().camera, dx, dy);
        } else {
          CameraControl::pan(image().camera, dx, dy,
                             std::max<std::uint32_t>(1, presenter_.height()));
        }
        moved();
      } else if (cmd == "zoom") {
        zoom(command.value("steps", 1.0));
      } else if (cmd == "key" && key_code(command.value("key", "")) != GLFW_KEY_UNKNOWN) {
        key(key_code(command.value("key", "")));
      } else if (cmd == "screenshot") {
        take_screenshot();
      } else if (cmd == "error") {
        show_error(command.value("message", "the scene does not load"));
      } else {
        emit({{"event", "error"}, {"message", "stdin: not a command: " + *line}});
      }
    }
  }

  void reload(const std::filesystem::path& job) {
    auto scene = load_scene(job, options_);
    if (!scene) {
      show_error(scene.error().message);
      return;
    }
    // The camera stays where the user moved it; everything else is the file's.
    const CameraSpec camera = image().camera;
    retired_messages_ += scene_.engine->validation_messages();
    scene_ = std::move(scene).value();
    image().camera = camera;
    error_.clear();
    dirty_ = true;
    emit({{"event", "reloaded"}, {"job", job.string()}});
  }

  // The message goes over the last good frame (and the frames after it, which the last good scene
  // renders) until a reload succeeds; the event follows once it is on screen.
  void show_error(const std::string& message) {
    error_ = message;
    std::fprintf(stderr, "vkvol-preview: %s\n", message.c_str());
    bool shown = false;
    if (!iconified_ && last_image_.width > 0) {
      auto presented = presenter_.present(last_image_, error_);
      shown = presented && presented.value();
      if (!presented)
        std::fprintf(stderr, "vkvol-preview: %s\n", presented.error().message.c_str());
    }
    emit({{"event", "error"}, {"message", message}, {"shown", shown}});
    update_title();
  }

  Status render_and_show(bool moving) {
    ImageJob shown = image();
    reduced_ = false;
    if (moving && last_full_ms_ > kInteractiveMs) {
      const std::uint32_t divisor = last_full_ms_ > 4 * kInteractiveMs ? 4 : 2;
      shown.width = std::max<std::uint32_t>(1, shown.width / divisor);
      shown.height = std::max<std::uint32_t>(1, shown.height / divisor);
      reduced_ = true;
    }
    auto request = make_render_request(shown);
    if (!request) return request.error();
    auto rendered = scene_.engine->render(scene_.pipeline, request.value());
    if (!rendered) return rendered.error();
    const RenderResult& result = rendered.value();
    if (!reduced_) last_full_ms_ = result.gpu_ms;
    gpu_ms_ = result.gpu_ms;
    samples_per_s_ =
        result.gpu_ms > 0 ? static_cast<double>(result.samples) / (result.gpu_ms * 1e-3) : 0;
    cut_ = result.cut_invocations;
    auto shown_ok = presenter_.present(result.image, error_);
    if (!shown_ok) return shown_ok.error();
    if (presenter_.swapchains() != swapchains_) {
      swapchains_ = presenter_.swapchains();
      emit({{"event", "swapchain"},
            {"count", swapchains_},
            {"width", presenter_.width()},
            {"height", presenter_.height()}});
    }
    ++frames_;
    dirty_ = false;
    emit({{"event", "frame"},
          {"frame", frames_},
          {"width", result.image.width},
          {"height", result.image.height},
          {"reduced", reduced_},
          {"presented", shown_ok.value()},
          {"error_shown", !error_.empty()},
          {"gpu_ms", result.gpu_ms},
          {"samples", result.samples},
          {"cut_invocations", result.cut_invocations},
          {"invalid_samples", result.invalid_samples}});
    if (shown_ok.value()) last_image_ = std::move(rendered.value().image);
    return ok_status();
  }

  // The current values at the image's full resolution, written as vkvol-runner writes an image
  // (EXR with the job's metadata and these values, PNG preview), with an event that gives the
  // values, from which `vkvol preview` writes the TOML that `vkvol render` reproduces it from.
  void take_screenshot() {
    const ImageJob& shown = image();
    const CameraSpec& camera = shown.camera;
    json values = {{"camera",
                    {{"eye", camera.eye},
                     {"target", camera.target},
                     {"up", camera.up},
                     {"fov_y_deg", camera.fov_y_deg}}},
                   {"render", {{"steps", shown.render.steps}}},
                   {"volume", {{"density", shown.volume.density}, {"time", shown.volume.time}}}};
    Status written = [&]() -> Status {
      auto request = make_render_request(shown);
      if (!request) return request.error();
      auto rendered = scene_.engine->render(scene_.pipeline, request.value());
      if (!rendered) return rendered.error();
      std::error_code error;
      std::filesystem::create_directories(screenshots_, error);
      if (error) {
        return input_error(screenshots_.string() + ": cannot create: " + error.message());
      }
      const std::string stem = shown.name + "-" + std::to_string(++screenshots_taken_);
      json metadata = shown.metadata;
      metadata["preview_values"] = values;
      const std::filesystem::path exr = screenshots_ / (stem + ".exr");
      const std::filesystem::path png = screenshots_ / (stem + ".png");
      const ImageRGBA& pixels = rendered.value().image;
      if (Status ok = write_exr(exr, pixels, scene_.shader_hash, metadata); !ok) return ok;
      const AlphaMeaning alpha = shown.render.mode == RenderMode::kAbsorption
                                     ? AlphaMeaning::kComposited
                                     : AlphaMeaning::kPremultiplied;
      if (Status ok = write_png_preview(png, pixels, alpha); !ok) return ok;
      emit({{"event", "screenshot"},
            {"exr", exr.string()},
            {"png", png.string()},
            {"values", values},
            {"cut_invocations", rendered.value().cut_invocations}});
      return ok_status();
    }();
    if (!written) show_error("screenshot: " + written.error().message);
  }

  void update_title() {
    const ImageJob& shown = image();
    char stats[256];
    std::snprintf(stats, sizeof stats,
                  "%s  steps %u  density %.3g  t %.2f%s | %.1f ms GPU  %.1f M samples/s%s%s",
                  technique_name(shown.technique), shown.render.steps, shown.volume.density,
                  shown.volume.time, playing_ ? " (playing)" : "", gpu_ms_, samples_per_s_ * 1e-6,
                  reduced_ ? "  (reduced while moving)" : "",
                  cut_ > 0 ? "  LOOPS CUT: not what the shader computes" : "");
    std::string title = "vkvol preview: " + shown.name + " | " + stats;
    if (!error_.empty()) title = "vkvol preview: ERROR " + error_ + " | last good frame shown";
    glfwSetWindowTitle(window_, title.c_str());
  }

  GLFWwindow* window_;
  Presenter& presenter_;
  Scene scene_;
  EngineOptions options_;
  std::filesystem::path screenshots_;
  std::uint32_t screenshots_taken_ = 0;
  Commands commands_;
  std::string error_;
  std::string failure_;   // a Vulkan error met in a callback: the loop ends with it
  ImageRGBA last_image_;  // the frame on screen, shown again under an error
  bool iconified_ = false;
  bool dirty_ = true;
  bool quit_ = false;
  bool playing_ = false;
  bool reduced_ = false;
  bool left_down_ = false;
  bool right_down_ = false;
  double played_at_ = 0;
  double mouse_x_ = 0;
  double mouse_y_ = 0;
  double last_full_ms_ = 0;
  double gpu_ms_ = 0;
  double samples_per_s_ = 0;
  std::uint32_t cut_ = 0;
  std::int64_t forced_ = 0;
  std::uint64_t frames_ = 0;
  std::uint32_t swapchains_ = 0;
  std::uint32_t retired_messages_ = 0;
  Clock::time_point last_move_{};
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("vkvol-preview: a live window on a job's first image");
  std::filesystem::path job_path;
  EngineOptions options;
  std::string cache_dir;
  std::uint64_t frame_limit = 0;
  int width = 0;
  int height = 0;
  app.add_option("job", job_path, "job.json written by the pipeline")->required();
  app.add_option("--device", options.device_selector,
                 "Device index, or a substring of the device or driver name; lavapipe by default");
  app.add_flag("--validation", options.validation,
               "Enable the Khronos validation layer; exit 4 when it reported anything");
  app.add_option("--cache-dir", cache_dir, "SPIR-V and pipeline caches");
  app.add_option("--frames", frame_limit, "Quit after N frames (0: run until closed)");
  app.add_option("--window", width, "Window width (default: the image's)");
  app.add_option("--window-height", height, "Window height (default: the image's)");
  std::filesystem::path screenshots;
  app.add_option("--screenshots", screenshots,
                 "Where the S key writes EXR and PNG (default: screenshots/ beside the job)");
  CLI11_PARSE(app, argc, argv);
  options.cache_dir = cache_dir;

  glfwSetErrorCallback(
      [](int, const char* text) { std::fprintf(stderr, "vkvol-preview: GLFW: %s\n", text); });
  if (!glfwInit()) {
    return fail(
        "cannot open a window: no display (is DISPLAY set, or a Wayland session "
        "running? Under CI run it in xvfb-run)",
        3);
  }
  if (!glfwVulkanSupported()) {
    glfwTerminate();
    return fail("GLFW finds no Vulkan loader with surface support for this display", 3);
  }
  auto scene = load_scene(job_path, options);
  if (!scene) {
    glfwTerminate();
    return fail(scene.error().message, static_cast<int>(scene.error().kind));
  }
  const ImageJob& image = scene.value().job.images[0];
  glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
  GLFWwindow* window =
      glfwCreateWindow(width > 0 ? width : int(image.width),
                       height > 0 ? height : int(image.height), "vkvol preview", nullptr, nullptr);
  if (window == nullptr) {
    glfwTerminate();
    return fail("cannot create a window on this display", 3);
  }
  int code = 0;
  {
    auto presenter =
        create_presenter(window, options.validation, scene.value().engine->device().name);
    if (!presenter) {
      code = fail(presenter.error().message, 3);
    } else {
      emit({{"event", "window"},
            {"device", presenter.value()->device_name()},
            {"engine_device", scene.value().engine->device().name}});
      if (screenshots.empty()) screenshots = job_path.parent_path() / "screenshots";
      Viewer viewer(window, *presenter.value(), std::move(scene).value(), options, screenshots);
      code = viewer.run(frame_limit);
    }
  }
  glfwDestroyWindow(window);
  glfwTerminate();
  // Not fflush(nullptr): that locks stdin too, which the reader thread holds while it waits
  // for a line. The reader is not joined either: the process ends around it.
  std::fflush(stdout);
  std::fflush(stderr);
  std::_Exit(code);
}

}  // namespace vkvol::preview

int main(int argc, char** argv) { return vkvol::preview::main(argc, argv); }
