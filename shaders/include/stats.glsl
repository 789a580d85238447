// What every invocation reports besides its pixel, in the stats buffer (vkvol_interface.h): the
// volume function's evaluations per tile of pixels, whether the driver cut the invocation's loops
// short, and how many samples had an extinction that is not a finite number >= 0.
#ifndef VKVOL_STATS_GLSL
#define VKVOL_STATS_GLSL

layout(binding = VKVOL_BINDING_STATS) buffer StatsBlock {
  uint stats_counters[VKVOL_STATS_HEADER];
  uint samples_per_tile[];  // VKVOL_WORKGROUP_SIZE^2 pixels each, row by row
};

// Samples of this invocation whose extinction was refused (see vkvol_checked_extinction).
uint vkvol_invalid_samples = 0u;

// Whether this invocation's ray reached its cap of pc.steps samples with medium left on its chord
// (a step length or majorant steps), so that the runner reports it.
bool vkvol_ray_capped = false;

// A sample's extinction as every march uses it: NaN, infinite and negative values count as no
// medium at all (0), the same in the eye march, the shadow march and the slices, and are counted,
// so that the runner reports them instead of an image that hides them or is poisoned by them.
float vkvol_checked_extinction(float extinction) {
  if (isnan(extinction) || isinf(extinction) || extinction < 0.0) {
    ++vkvol_invalid_samples;
    return 0.0;
  }
  return extinction;
}

// lavapipe (gallivm) gives each invocation one budget of VKVOL_LAVAPIPE_LOOP_LIMIT back-edges for
// all of its loops; once it is spent, every loop ends after its current iteration, and the
// invocation runs on to write a plausible, wrong pixel. Whether that happened anywhere before
// this point shows in one more loop of two iterations: a cut budget lets it run only one. Its
// trip count is 2 written so that no compiler can fold it (the image size is below 2^30), and on
// a device without such a limit it always runs twice.
bool vkvol_loops_were_cut() {
  uint want = 2u + (pc.width >> 30u);
  uint turns = 0u;
  for (uint i = 0u; i < want; ++i) {
    ++turns;
  }
  return turns != want;
}

// Called once at the end of every invocation, after all of its loops; `cut_pixel` is
// 1 + y * width + x of the pixel it rendered, or 0 for an invocation that rendered none (the
// light pass).
void vkvol_report_counters(uint cut_pixel) {
  if (vkvol_loops_were_cut()) {
    atomicAdd(stats_counters[VKVOL_STATS_CUT_INVOCATIONS], 1u);
    if (cut_pixel > 0u) atomicMax(stats_counters[VKVOL_STATS_CUT_PIXEL], cut_pixel);
  }
  if (vkvol_ray_capped) atomicAdd(stats_counters[VKVOL_STATS_CAPPED_RAYS], 1u);
  if (vkvol_invalid_samples > 0u) {
    atomicAdd(stats_counters[VKVOL_STATS_INVALID_SAMPLES], vkvol_invalid_samples);
  }
}

// Called once at the end of every invocation that rendered `pixel`, after all of its loops.
void vkvol_report_invocation(uvec2 pixel) {
  vkvol_report_counters(1u + pixel.y * pc.width + pixel.x);
}

// Adds a fragment's samples to its tile (the raster techniques; the compute marcher sums its
// workgroup's first and writes the tile once).
void vkvol_count_fragment_samples(uvec2 pixel, uint samples) {
  uint tiles_x = (pc.width + VKVOL_WORKGROUP_SIZE - 1u) / VKVOL_WORKGROUP_SIZE;
  uvec2 tile = pixel / VKVOL_WORKGROUP_SIZE;
  atomicAdd(samples_per_tile[tile.y * tiles_x + tile.x], samples);
}

#endif  // VKVOL_STATS_GLSL
