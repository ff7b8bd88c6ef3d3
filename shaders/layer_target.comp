#version 450
#extension GL_GOOGLE_include_directive : require
// Weighted SART, per frame: the weighted, convolved focal stack of equation 4,
// target_j = sum_i w_ij (J_i * c_ij), for one panel j, over up to 8 terms (focal images i) per
// pipeline: a stack with more takes several passes, each adding to what the one before left.
// With `plain`, also plain SART's (every w_ij = 1) from the same convolutions, for the plain
// iterations that follow the weighted ones: each J_i * c_ij is computed once a frame.
//
// The kernel floats (layer_kernels.glsl): per term (8 of them) 4, of which the first is its
// focal image and the second w_ij, then each term's kernel c_ij in order. An invocation makes
// two neighbouring pixels of a row.
#include "layer_kernels.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(std430, set = 0, binding = 1) buffer Target { vec4 target[]; };
layout(std430, set = 0, binding = 2) buffer PlainTarget { vec4 plain_target[]; };
layout(constant_id = 1) const bool plain = false;       // also write plain_target
layout(constant_id = 2) const bool accumulate = false;  // add to the targets instead
layout(constant_id = 3) const int term_count = 1;
layout(constant_id = 4) const int radius_0 = 0;
layout(constant_id = 5) const int radius_1 = 0;
layout(constant_id = 6) const int radius_2 = 0;
layout(constant_id = 7) const int radius_3 = 0;
layout(constant_id = 8) const int radius_4 = 0;
layout(constant_id = 9) const int radius_5 = 0;
layout(constant_id = 10) const int radius_6 = 0;
layout(constant_id = 11) const int radius_7 = 0;
layout(push_constant) uniform Params {
  ivec2 size;
  int panel;
} pc;

const int term_floats = 8 * 4;
vec4 sums[2] = vec4[](vec4(0.0), vec4(0.0)), plain_sums[2] = vec4[](vec4(0.0), vec4(0.0));

// Adds term t, whose kernel has radius r and starts at kernel_float(first), at pixels p and
// p + (1, 0); returns where the next term's kernel starts.
int add_term(int t, int r, int first, ivec2 p) {
  if (t >= term_count) return first;
  vec4 c[2] = vec4[](vec4(0.0), vec4(0.0));
  convolved_pair(int(kernel_float(4 * t)), r, first, p, pc.size, c[0], c[1]);
  const float w = kernel_float(4 * t + 1);
  for (int i = 0; i < 2; ++i) {
    sums[i] += w * c[i];
    if (plain) plain_sums[i] += c[i];
  }
  return first + (2 * r + 1) * (2 * r + 1);
}

void main() {
  const ivec2 p = ivec2(gl_GlobalInvocationID.xy) * ivec2(2, 1);  // and p + (1, 0)
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  // Written out, not a loop over the terms: each radius must be a constant where it bounds a
  // loop.
  int first = add_term(0, radius_0, term_floats, p);
  first = add_term(1, radius_1, first, p);
  first = add_term(2, radius_2, first, p);
  first = add_term(3, radius_3, first, p);
  first = add_term(4, radius_4, first, p);
  first = add_term(5, radius_5, first, p);
  first = add_term(6, radius_6, first, p);
  add_term(7, radius_7, first, p);
  for (int i = 0; i < 2; ++i) {
    if (p.x + i >= pc.size.x) break;
    const int index = (pc.panel * pc.size.y + p.y) * pc.size.x + p.x + i;
    if (accumulate) {
      target[index] += sums[i];
      if (plain) plain_target[index] += plain_sums[i];
    } else {
      target[index] = sums[i];
      if (plain) plain_target[index] = plain_sums[i];
    }
  }
}
