// Shared by the decomposition passes (layer_sart.comp, layer_target.comp). The images a pass
// reads (the focal stack or the panels) are stacked vertically in one RGBA32F storage image
// (linear RGB + unused), image i in rows [i * height, (i + 1) * height); pixels outside an
// image repeat its nearest edge pixel.
//
// A pass's kernels are floats in a uniform block, which lavapipe loads once for all lanes where
// the index is a constant (it gathers a float from an image or a storage buffer lane by lane),
// or, for kernels too wide to fit one, in the same buffer as a storage buffer. Their radii are
// specialization constants, so that every loop over a kernel has a constant trip count
// (lavapipe runs a loop whose bounds it loads masked, per lane). Together the two were 55 % of
// SART's time.
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D stacked;
layout(std140, set = 0, binding = 3) uniform KernelUniforms {
  vec4 uniform_floats[4096];  // 64 KiB: kernel_uniform_bytes in decomposer.cpp
};
layout(std430, set = 0, binding = 4) readonly buffer KernelStorage { float stored_floats[]; };
layout(constant_id = 0) const bool kernels_in_storage = false;

float kernel_float(int i) {
  return kernels_in_storage ? stored_floats[i] : uniform_floats[i >> 2][i & 3];
}

// Image `image` of `stacked` convolved with the kernel of radius r (a constant where it is
// called) whose (2r + 1)^2 weights, row-major, start at kernel_float(first), at pixels p and
// p + (1, 0), added to `left` and `right`. Two neighbours at once share all but one texel of
// each row of the kernel: 30 % less time for SART at 1024x602 (four at once were faster still
// for radii up to 2, and far slower for wider ones, whose loops are not unrolled).
void convolved_pair(int image, int r, int first, ivec2 p, ivec2 size, inout vec4 left,
                    inout vec4 right) {
  for (int dy = -r; dy <= r; ++dy) {
    const int y = image * size.y + clamp(p.y + dy, 0, size.y - 1);
    const int row = first + (dy + r) * (2 * r + 1) + r;  // the weight of dx = 0
    for (int dx = -r; dx <= r + 1; ++dx) {
      const vec4 texel = imageLoad(stacked, ivec2(clamp(p.x + dx, 0, size.x - 1), y));
      if (dx <= r) left += kernel_float(row + dx) * texel;
      if (dx > -r) right += kernel_float(row + dx - 1) * texel;
    }
  }
}
