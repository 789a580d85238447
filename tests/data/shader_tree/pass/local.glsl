// Included from beside the including file.
vec4 tint(vec4 c) { return c * vec4(1.0, 0.9, 0.8, 1.0); }
