#include "render_loop.hpp"

#include <algorithm>
#include <chrono>
#include <future>
#include <optional>
#include <string>
#include <system_error>
#include <utility>

#include "events.hpp"
#include "image_io.hpp"
#include "loop_budget.hpp"
#include "manifest.hpp"

namespace vkvol {

namespace {

using nlohmann::json;

double median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const std::size_t middle = values.size() / 2;
  return values.size() % 2 ? values[middle] : 0.5 * (values[middle - 1] + values[middle]);
}

// Image i's files are written on a second thread while image i + 1 renders (on a CPU device,
// while it warms up): on a GPU the writes (EXR and PNG encoding) would otherwise be most of a
// sweep's time. Its manifest entry and event follow once its files are in place, in order.
class ImageWriter {
 public:
  ImageWriter(json& images, std::size_t image_count) : images_(images), image_count_(image_count) {}

  // Starts writing one image's files; the previous image's must be finished.
  void start(const std::filesystem::path& out_dir, const ImageJob& image,
             const std::string& shader_hash, json entry, ImageRGBA pixels) {
    VKVOL_ASSERT(!pending_);
    const ImageFiles files = image_files(image);
    const AlphaMeaning alpha = image.render.mode == RenderMode::kAbsorption
                                   ? AlphaMeaning::kComposited
                                   : AlphaMeaning::kPremultiplied;
    auto write = [out = out_dir, files, hash = shader_hash, metadata = image.metadata, alpha,
                  pixels = std::move(pixels)]() -> Status {
      if (Status ok = write_exr(out / files.exr, pixels, hash, metadata); !ok) return ok;
      Status preview = write_png_preview(out / files.png, pixels, alpha);
      if (!preview) {
        std::error_code ignored;  // an image is its EXR and its PNG, or neither
        std::filesystem::remove(out / files.exr, ignored);
      }
      return preview;
    };
    pending_ = Pending{std::async(std::launch::async, std::move(write)), std::move(entry)};
  }

  // Waits for the pending image's files; once they are written, adds its entry and emits its
  // event. Nothing pending: nothing to do.
  Status finish() {
    if (!pending_) return ok_status();
    Status written = pending_->written.get();
    json entry = std::move(pending_->entry);
    pending_.reset();
    if (!written) return written;
    images_.push_back(entry);
    emit_image_event(entry, image_count_);
    return ok_status();
  }

 private:
  struct Pending {
    std::future<Status> written;
    json entry;
  };
  std::optional<Pending> pending_;
  json& images_;
  std::size_t image_count_;
};

// An image the driver cut short is refused: its pixels are not what the shader computes.
Status check_not_cut(const RenderResult& result, const RenderRequest& request) {
  if (result.cut_invocations == 0) return ok_status();
  std::string where =
      " (in a " + std::to_string(request.width) + "x" + std::to_string(request.height) + " image";
  if (result.cut_pixel) {
    where += ", pixel (" + std::to_string(result.cut_pixel->x) + ", " +
             std::to_string(result.cut_pixel->y) + ") among them";
  }
  return Error{ErrorKind::kCut,
               "the driver cut the loops of " + std::to_string(result.cut_invocations) +
                   " shader invocation(s) short" + where + "): lavapipe ends an invocation's " +
                   "loops after " + std::to_string(VKVOL_LAVAPIPE_LOOP_LIMIT) +
                   " iterations in all, so the image is not what the shader computes; lower "
                   "render.steps, lighting.shadow_steps or the volume function's own loops, or "
                   "render on a GPU"};
}

struct TimedRender {
  RenderResult result;  // the last run's
  ImageTimes times;
};

Result<TimedRender> render_timed(Engine& engine, PipelineHandle pipeline,
                                 const RenderRequest& request, std::uint32_t repeat) {
  TimedRender timed;
  std::vector<double> cpu_runs;
  for (std::uint32_t run = 0; run < repeat; ++run) {
    const auto render_start = std::chrono::steady_clock::now();
    auto rendered = engine.render(pipeline, request);
    if (!rendered) return rendered.error();
    cpu_runs.push_back(since_ms(render_start));
    if (Status ok = check_not_cut(rendered.value(), request); !ok) return ok.error();
    timed.times.gpu_ms_runs.push_back(rendered.value().gpu_ms);
    timed.result = std::move(rendered).value();
  }
  timed.times.gpu_ms = median(timed.times.gpu_ms_runs);
  timed.times.cpu_ms = median(cpu_runs);
  timed.times.samples = timed.result.samples;
  timed.times.invalid_samples = timed.result.invalid_samples;
  timed.times.capped_rays = timed.result.capped_rays;
  timed.times.nonfinite_pixels = count_nonfinite_pixels(timed.result.image);
  return timed;
}

struct LoopState {
  Engine& engine;
  ImageWriter& writer;
  const RenderOptions& options;
  bool cpu_device;
};

Status render_image(LoopState& loop, const ImageJob& image, std::size_t index,
                    const RenderRequest& request, const Permutation& permutation) {
  const auto failed = [&](const Error& error) {
    (void)loop.writer.finish();  // images 0 ... index - 1 stay complete
    return error.within("images[" + std::to_string(index) + "] (" + image.name + ")");
  };
  if (loop.options.warm_up) {
    auto warm = loop.engine.render(permutation.pipeline, request);
    if (!warm) return failed(warm.error());
    if (Status ok = check_not_cut(warm.value(), request); !ok) return failed(ok.error());
  }
  // On a CPU device (lavapipe) the writes would compete with the timed renders for the
  // cores: there they overlap the warm-up only. A GPU's timestamps do not feel them.
  if (loop.cpu_device) {
    if (Status ok = loop.writer.finish(); !ok) return ok;
  }
  auto timed =
      render_timed(loop.engine, permutation.pipeline, request, std::max(loop.options.repeat, 1u));
  if (!timed) return failed(timed.error());
  if (Status ok = loop.writer.finish(); !ok) return ok;
  TimedRender& t = timed.value();
  json entry = image_entry(image, index, permutation.hash, t.times);
  loop.writer.start(loop.options.out_dir, image, permutation.hash, std::move(entry),
                    std::move(t.result.image));
  return ok_status();
}

}  // namespace

Result<RenderedImages> render_images(Engine& engine, const Job& job,
                                     const std::vector<RenderRequest>& requests,
                                     const Permutations& permutations,
                                     const RenderOptions& options) {
  RenderedImages rendered{json::array(), json::array()};
  ImageWriter writer(rendered.images, job.images.size());
  LoopState loop{engine, writer, options, engine.device().type == "cpu"};
  for (std::size_t i = 0; i < job.images.size(); ++i) {
    const ImageJob& image = job.images[i];
    const Permutation& permutation = permutations.at(permutation_key(image));
    Status ok = check_image_loop_budget(engine.device(), image, i, requests[i]);
    if (ok) ok = render_image(loop, image, i, requests[i], permutation);
    if (ok) continue;
    // An image that is not what its shader computes fails alone; the others render. Anything
    // else (the device, the disk, a timeout) ends the job.
    if (ok.error().kind != ErrorKind::kCut) return ok.error();
    if (Status written = writer.finish(); !written) return written.error();
    rendered.failed.push_back(failed_entry(image, i, ok.error()));
    emit_failed_event(rendered.failed.back(), job.images.size());
  }
  if (Status ok = writer.finish(); !ok) return ok.error();
  return rendered;
}

}  // namespace vkvol
