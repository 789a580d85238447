// Included by main.comp; its second function has an error of its own.
float shade(float x) { return x * 0.5; }
float broken(float x) { return x + missing_constant; }
