#include "run_job.hpp"

#include <chrono>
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

Status create_out_dir(const std::filesystem::path& out_dir) {
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) return input_error(out_dir.string() + ": cannot create: " + error.message());
  return ok_status();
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
  Permutations& permutations = compiled.value();

  EngineOptions engine_options = options.engine;
  engine_options.cache_dir = options.cache_dir;
  auto engine_result = make_engine(engine_options);
  if (!engine_result) return engine_result.error();
  Engine& engine = *engine_result.value();
  const std::vector<RenderRequest>& requests = inputs.value().requests;
  if (Status ok = check_loop_budget(engine.device(), job, requests); !ok) return ok;
  emit({{"event", "start"},
        {"images", job.images.size()},
        {"device", engine.device().name},
        {"driver", engine.device().driver_info}});

  if (Status ok = create_pipelines(engine, permutations); !ok) return ok;
  if (Status ok = upload_job_inputs(engine, job, inputs.value()); !ok) return ok;
  if (Status ok = create_out_dir(options.out_dir); !ok) return ok;
  auto images = render_images(engine, job, requests, permutations, options);
  if (!images) return images.error();
  engine.save_caches();
  return write_manifest(engine, permutations, std::move(images).value(), options, started);
}

}  // namespace vkvol
