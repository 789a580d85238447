#include "run_job.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <system_error>

#include <nlohmann/json.hpp>

#include "events.hpp"
#include "job_inputs.hpp"
#include "loop_budget.hpp"
#include "manifest.hpp"
#include "permutations.hpp"
#include "render_loop.hpp"

namespace vkvol {

namespace {

// The output folder, made and proved writable before any device work: a file is created in it
// and removed again.
Status create_out_dir(const std::filesystem::path& out_dir) {
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) return input_error(out_dir.string() + ": cannot create: " + error.message());
  const std::filesystem::path probe = out_dir / ".vkvol-write-test";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return input_error(out_dir.string() + ": cannot write into it: " + std::strerror(errno));
  }
  ::close(fd);
  std::filesystem::remove(probe, error);
  return ok_status();
}

// Everything from the device's first use on.
Status render_on(Engine& engine, const Job& job, const JobInputs& inputs,
                 Permutations& permutations, const RenderOptions& options,
                 std::chrono::steady_clock::time_point started) {
  const std::vector<RenderRequest>& requests = inputs.requests;
  if (Status ok = check_loop_budget(engine.device(), job, requests); !ok) return ok;
  emit({{"event", "start"},
        {"images", job.images.size()},
        {"device", engine.device().name},
        {"driver", engine.device().driver_info}});

  if (Status ok = create_pipelines(engine, permutations); !ok) return ok;
  if (Status ok = upload_job_inputs(engine, job, inputs); !ok) return ok;
  auto images = render_images(engine, job, requests, permutations, options);
  if (!images) return images.error();
  engine.save_caches();
  return write_manifest(engine, permutations, std::move(images).value(), options, started);
}

}  // namespace

Status run_render(const RenderOptions& options, const EngineFactory& make_engine) {
  const auto started = std::chrono::steady_clock::now();
  auto loaded = load_job(options.job_path);
  if (!loaded) return loaded.error();
  const Job& job = loaded.value();

  // Everything that can be checked without a device is checked before any output is written.
  auto inputs = load_job_inputs(job);
  if (!inputs) return inputs.error();
  auto compiled = compile_permutations(job, options.cache_dir);
  if (!compiled) return compiled.error();
  if (Status ok = create_out_dir(options.out_dir); !ok) return ok;

  EngineOptions engine_options = options.engine;
  engine_options.cache_dir = options.cache_dir;
  auto engine = make_engine(engine_options);
  if (!engine) return engine.error();
  return let_go_if_timed_out(engine.value(), render_on(*engine.value(), job, inputs.value(),
                                                       compiled.value(), options, started));
}

}  // namespace vkvol
