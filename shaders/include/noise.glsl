// Ken Perlin's Improved Noise ("Improving Noise", SIGGRAPH 2002) with his permutation table, so
// the shader reproduces the reference implementation's values, and turbulence built from it.
// The lattice hash is integer table look-up (no fract(sin(x) * big)); the noise has period 256 on
// every axis, which lets callers wrap large coordinates (time offsets) without changing it.
#ifndef VKVOL_NOISE_GLSL
#define VKVOL_NOISE_GLSL

const int kPerlinPermutation[256] = int[256](
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225,
    140, 36, 103, 30, 69, 142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148,
    247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117, 35, 11, 32,
    57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175,
    74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122,
    60, 211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54,
    65, 25, 63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169,
    200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173, 186, 3, 64,
    52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212,
    207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213,
    119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9,
    129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104,
    218, 246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162, 241,
    81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157,
    184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93,
    222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180);

int vkvol_perm(int i) {
  return kPerlinPermutation[i & 255];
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
  int a = vkvol_perm(i.x) + i.y;
  int aa = vkvol_perm(a) + i.z;
  int ab = vkvol_perm(a + 1) + i.z;
  int b = vkvol_perm(i.x + 1) + i.y;
  int ba = vkvol_perm(b) + i.z;
  int bb = vkvol_perm(b + 1) + i.z;
  float x = f.x, y = f.y, z = f.z;
  return mix(mix(mix(vkvol_grad(vkvol_perm(aa), x, y, z),
                     vkvol_grad(vkvol_perm(ba), x - 1.0, y, z), w.x),
                 mix(vkvol_grad(vkvol_perm(ab), x, y - 1.0, z),
                     vkvol_grad(vkvol_perm(bb), x - 1.0, y - 1.0, z), w.x),
                 w.y),
             mix(mix(vkvol_grad(vkvol_perm(aa + 1), x, y, z - 1.0),
                     vkvol_grad(vkvol_perm(ba + 1), x - 1.0, y, z - 1.0), w.x),
                 mix(vkvol_grad(vkvol_perm(ab + 1), x, y - 1.0, z - 1.0),
                     vkvol_grad(vkvol_perm(bb + 1), x - 1.0, y - 1.0, z - 1.0), w.x),
                 w.y),
             w.z);
}

// Turbulence (Perlin 1985): the sum of |noise| over octaves of doubling frequency and halving
// amplitude. The offset (already wrapped to [0, 256)) is scaled per octave and wrapped again;
// both steps are exact in fp32, since the scale is a power of two.
float vkvol_turbulence(vec3 p, vec3 offset, int octaves) {
  float sum = 0.0;
  float scale = 1.0;
  for (int octave = 0; octave < octaves; ++octave) {
    vec3 octave_offset = mod(offset * scale, kNoisePeriod);
    sum += abs(vkvol_noise(p * scale + octave_offset)) / scale;
    scale *= 2.0;
  }
  return sum;
}

#endif  // VKVOL_NOISE_GLSL
