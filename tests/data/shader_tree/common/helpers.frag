#version 450
// A stage extension but no main(): only included.
float helper(float x) { return x * x; }
