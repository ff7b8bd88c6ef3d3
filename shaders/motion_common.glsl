// Shared by the motion-compensation kernels (runtime/motion; the C++ references in
// tests/motion mirror every function here).

// PCG-style integer hash: the random search's candidates, reproducible on the CPU.
uint motion_hash(uint v) {
  uint state = v * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// A value in [-1, 1] from the pixel, the step and a stream index.
float motion_random(ivec2 p, int step, int stream, uint seed) {
  uint h = motion_hash(uint(p.x) ^ motion_hash(uint(p.y) ^ motion_hash(uint(step * 4 + stream) ^ seed)));
  return float(h & 0xffffu) / 32767.5 - 1.0;
}

ivec2 clamp_pixel(ivec2 p, ivec2 size) {
  return clamp(p, ivec2(0), size - 1);
}
