// Shared by the layered-display decomposition passes: images are packed one after another in
// storage buffers, one vec4 (linear RGB + unused) per pixel; a kernel is a table entry that
// points at its (2r+1)^2 weights. Pixels outside the image repeat the nearest edge pixel.
struct KernelEntry {
  int offset;  // first weight in `weights`
  int radius;
  float scale;  // multiplies every weight (the focal-image weight w_ij, or 1)
  float unused;
};
layout(std430, set = 0, binding = 0) readonly buffer Source { vec4 source[]; };
layout(std430, set = 0, binding = 2) readonly buffer Table { KernelEntry table[]; };
layout(std430, set = 0, binding = 3) readonly buffer Weights { float weights[]; };

// Image `image` of `source` convolved with the kernel of table[entry], at pixel p.
vec4 blurred(int image, int entry, ivec2 p, ivec2 size) {
  KernelEntry k = table[entry];
  int base = image * size.x * size.y;
  int width = 2 * k.radius + 1;
  vec4 sum = vec4(0.0);
  for (int dy = -k.radius; dy <= k.radius; ++dy) {
    int y = clamp(p.y + dy, 0, size.y - 1);
    int row = k.offset + (dy + k.radius) * width + k.radius;
    for (int dx = -k.radius; dx <= k.radius; ++dx) {
      float w = weights[row + dx];
      if (w == 0.0) continue;
      int x = clamp(p.x + dx, 0, size.x - 1);
      sum += w * source[base + y * size.x + x];
    }
  }
  return k.scale * sum;
}
