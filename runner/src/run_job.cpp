#include "run_job.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include "device_limits.hpp"
#include "events.hpp"
#include "job_inputs.hpp"
#include "manifest.hpp"
#include "permutations.hpp"
#include "render_loop.hpp"

namespace vkvol {

namespace {

// The output folder, made and proved writable before any device work (a file is created in it
// and removed again); returns the folders it made, outermost first.
Result<std::vector<std::filesystem::path>> create_out_dir(const std::filesystem::path& out_dir) {
  std::vector<std::filesystem::path> made;
  for (std::filesystem::path p = out_dir; !p.empty() && !std::filesystem::exists(p);
       p = p.parent_path()) {
    made.insert(made.begin(), p);
    if (p == p.parent_path()) break;
  }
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
  return made;
}

// A run that failed before writing anything leaves no folder it made behind.
void remove_if_empty(const std::vector<std::filesystem::path>& made) {
  for (auto p = made.rbegin(); p != made.rend(); ++p) {
    std::error_code error;
    if (!std::filesystem::is_empty(*p, error) || error) return;
    std::filesystem::remove(*p, error);
  }
}

// Everything from the device's first use on: the job checked against the device before its
// files are read, then read, rendered and written.
Status render_on(Engine& engine, const Job& job, Permutations& permutations,
                 const RenderOptions& options, std::chrono::steady_clock::time_point started) {
  if (Status ok = check_job_fits(engine.device(), job); !ok) return ok;
  auto loaded = load_job_inputs(job, options.cache_dir);
  if (!loaded) return loaded.error();
  const JobInputs& inputs = loaded.value();
  for (const auto& [name, volume] : inputs.volumes) {
    if (Status ok = check_volume_fits(engine.device(), name, volume); !ok) return ok;
  }
  const std::vector<RenderRequest>& requests = inputs.requests;
  emit({{"event", "start"},
        {"images", job.images.size()},
        {"device", engine.device().name},
        {"driver", engine.device().driver_info}});

  if (Status ok = create_pipelines(engine, permutations); !ok) return ok;
  if (Status ok = upload_job_inputs(engine, job, inputs); !ok) return ok;
  auto rendered = render_images(engine, job, requests, permutations, options);
  if (!rendered) return rendered.error();
  engine.save_caches();
  return write_manifest(engine, permutations, std::move(rendered.value().images),
                        std::move(rendered.value().failed), options, started);
}

}  // namespace

Status run_render(const RenderOptions& options, const EngineFactory& make_engine) {
  const auto started = std::chrono::steady_clock::now();
  auto loaded = load_job(options.job_path);
  if (!loaded) return loaded.error();
  const Job& job = loaded.value();

  // The job, its shaders and the output folder are checked before the device is made; its files
  // are read once the device says they fit.
  auto compiled = compile_permutations(job, options.cache_dir);
  if (!compiled) return compiled.error();
  auto made = create_out_dir(options.out_dir);
  if (!made) return made.error();

  EngineOptions engine_options = options.engine;
  engine_options.cache_dir = options.cache_dir;
  auto engine = make_engine(engine_options);
  if (!engine) {
    remove_if_empty(made.value());
    return engine.error();
  }
  Status status = let_go_if_timed_out(
      engine.value(), render_on(*engine.value(), job, compiled.value(), options, started));
  if (!status) remove_if_empty(made.value());
  return status;
}

}  // namespace vkvol
