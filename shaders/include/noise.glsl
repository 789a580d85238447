// Ken Perlin's Improved Noise ("Improving Noise", SIGGRAPH 2002) with his permutation table, so
// the shader reproduces the reference implementation's values, and turbulence built from it.
// The lattice hash is integer table look-up (no fract(sin(x) * big)); the noise has period 256 on
// every axis, which lets callers wrap large coordinates (time offsets) without changing it.
#ifndef VKVOL_NOISE_GLSL
#define VKVOL_NOISE_GLSL

#ifndef VKVOL_FEATURE_OCTAVE_LIMIT
#define VKVOL_FEATURE_OCTAVE_LIMIT 0
#endif

// The permutation table lives in a uniform buffer filled by the host from perlin_permutation.h.
// Measured on lavapipe (256x256 fireball, 128 steps): a constant array indexed per call is copied
// to scratch memory and ran over 100x slower; a storage buffer took ~500 ms, this ~250 ms.
// Entry i holds the pair perm[i] | perm[i + 1] << 8: every look-up of the noise comes with its
// neighbour, so one load serves two and the noise makes 7 of them instead of 14 (on lavapipe each
// is a gather, lane by lane).
layout(binding = VKVOL_BINDING_NOISE, std140) uniform NoisePermutation {
  ivec4 kPerlinPermutationPairs4[64];
};

// (perm[i & 255], perm[(i + 1) & 255]).
ivec2 vkvol_perm2(int i) {
  int j = i & 255;
  int pair = kPerlinPermutationPairs4[j >> 2][j & 3];
  return ivec2(pair & 255, pair >> 8);
}

float vkvol_fade(float t) {
  return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

// The dot product of (x, y, z) with one of Perlin's 12 edge gradients, picked by the hash.
float vkvol_grad(int hash, float x, float y, float z) {
  int h = hash & 15;
  float u = h < 8 ? x : y;
  float v = h < 4 ? y : ((h == 12 || h == 14) ? x : z);
  return ((h & 1) == 0 ? u : -u) + ((h & 2) == 0 ? v : -v);
}

float vkvol_noise(vec3 p) {
  vec3 cell = floor(p);
  ivec3 i = ivec3(cell) & 255;
  vec3 f = p - cell;
  vec3 w = vec3(vkvol_fade(f.x), vkvol_fade(f.y), vkvol_fade(f.z));
  ivec2 px = vkvol_perm2(i.x);
  ivec2 pa = vkvol_perm2(px.x + i.y);
  ivec2 pb = vkvol_perm2(px.y + i.y);
  // The hashes of the 8 corners: .x at z, .y at z + 1.
  ivec2 haa = vkvol_perm2(pa.x + i.z);
  ivec2 hab = vkvol_perm2(pa.y + i.z);
  ivec2 hba = vkvol_perm2(pb.x + i.z);
  ivec2 hbb = vkvol_perm2(pb.y + i.z);
  float x = f.x, y = f.y, z = f.z;
  return mix(mix(mix(vkvol_grad(haa.x, x, y, z), vkvol_grad(hba.x, x - 1.0, y, z), w.x),
                 mix(vkvol_grad(hab.x, x, y - 1.0, z), vkvol_grad(hbb.x, x - 1.0, y - 1.0, z), w.x),
                 w.y),
             mix(mix(vkvol_grad(haa.y, x, y, z - 1.0), vkvol_grad(hba.y, x - 1.0, y, z - 1.0), w.x),
                 mix(vkvol_grad(hab.y, x, y - 1.0, z - 1.0),
                     vkvol_grad(hbb.y, x - 1.0, y - 1.0, z - 1.0), w.x),
                 w.y),
             w.z);
}

// Turbulence (Perlin 1985): the sum of |noise| over octaves of doubling frequency and halving
// amplitude. The offset (already wrapped to [0, 256)) is scaled per octave and wrapped again;
// both steps are exact in fp32, since the scale is a power of two.
//
// It stops early once the sum reaches `ceiling`: every octave left adds a term >= 0, and fp32
// addition of a term >= 0 never lowers a sum, so the whole sum would be >= ceiling too; a caller
// to which any sum past the ceiling gives the same sample (a transparent one) needs no more.
float vkvol_turbulence(vec3 p, vec3 offset, int octaves, float ceiling) {
  float sum = 0.0;
  float scale = 1.0;
  // A loop, not unrolled over the 8 octaves the scenes allow: the unrolled form measured 1.5x
  // slower on lavapipe. Its iterations count against lavapipe's loop budget (the runner checks).
  for (int octave = 0; octave < octaves; ++octave) {
    if (sum >= ceiling) break;
    vec3 octave_offset = mod(offset * scale, kNoisePeriod);
    sum += abs(vkvol_noise(p * scale + octave_offset)) / scale;
    scale *= 2.0;
  }
  return sum;
}

#if VKVOL_FEATURE_OCTAVE_LIMIT
// Turbulence of `octaves` octaves of which a sample resolves `resolved` (fractional): those are
// summed, the first unresolved one weighted by the fraction, and the rest of each octave stands
// in at its mean, so that leaving detail out keeps the average displacement (only its variation
// is lost) and the sum changes continuously with the spacing.
float vkvol_turbulence(vec3 p, vec3 offset, float resolved, int octaves, float ceiling) {
  float sum = 0.0;
  float scale = 1.0;
  int whole = int(resolved);
  for (int octave = 0; octave < octaves; ++octave) {
    if (sum >= ceiling) break;  // as above: the terms left are >= 0
    float weight = octave < whole ? 1.0 : (octave == whole ? resolved - float(whole) : 0.0);
    if (weight > 0.0) {
      vec3 octave_offset = mod(offset * scale, kNoisePeriod);
      sum += weight * abs(vkvol_noise(p * scale + octave_offset)) / scale;
    }
    sum += (1.0 - weight) * kNoiseMeanAbs / scale;
    scale *= 2.0;
  }
  return sum;
}
#endif

#endif  // VKVOL_NOISE_GLSL
