// Included through -I common: a Lambert term.
float lambert(vec3 n, vec3 l) { return max(dot(normalize(n), normalize(l)), 0.0); }
