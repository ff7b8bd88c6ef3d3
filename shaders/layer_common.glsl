// Shared by the layered-display decomposition passes: the images a pass reads (the focal stack
// or the panels) are stacked vertically in one RGBA32F storage image (linear RGB + unused), image
// i in rows [i * height, (i + 1) * height); a kernel is a table entry that points at its
// (2r+1)^2 weights. Pixels outside the image repeat the nearest edge pixel.
struct KernelEntry {
  int offset;  // first weight in `weights`
  int radius;
  float scale;  // multiplies every weight (the focal-image weight w_ij, or 1)
  float unused;
};
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D source;
layout(std430, set = 0, binding = 2) readonly buffer Table { KernelEntry table[]; };
// The weights in rows of 4096 (weight_row_length in decomposer.cpp): weight i at (i % 4096, i / 4096).
layout(set = 0, binding = 3, r32f) uniform readonly image2D weights;

// Image `image` of `source` convolved with the weights of table[entry] (not yet scaled), at
// pixel p.
vec4 kernel_sum(int image, int entry, ivec2 p, ivec2 size) {
  const KernelEntry k = table[entry];
  int base = image * size.y;
  int width = 2 * k.radius + 1;
  vec4 sum = vec4(0.0);
  for (int dy = -k.radius; dy <= k.radius; ++dy) {
    int y = base + clamp(p.y + dy, 0, size.y - 1);
    int row = k.offset + (dy + k.radius) * width + k.radius;
    for (int dx = -k.radius; dx <= k.radius; ++dx) {
      int i = row + dx;
      float w = imageLoad(weights, ivec2(i & 4095, i >> 12)).x;
      if (w == 0.0) continue;
      int x = clamp(p.x + dx, 0, size.x - 1);
      sum += w * imageLoad(source, ivec2(x, y));
    }
  }
  return sum;
}

// Image `image` of `source` convolved with the kernel of table[entry], at pixel p.
vec4 blurred(int image, int entry, ivec2 p, ivec2 size) {
  return table[entry].scale * kernel_sum(image, entry, p, size);
}
