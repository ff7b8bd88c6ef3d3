#version 450
#extension GL_GOOGLE_include_directive : require
// Weighted SART, per frame: the weighted, convolved focal stack of equation 4,
// target_j = sum_i w_ij (J_i * c_ij), for one panel j. Entries j * F + i of the table hold c_ij.
#include "layer_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(std430, set = 0, binding = 1) writeonly buffer Target { vec4 target[]; };
layout(push_constant) uniform Params {
  ivec2 size;
  int panel;
  int focal_images;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  vec4 sum = vec4(0.0);
  for (int i = 0; i < pc.focal_images; ++i) {
    int entry = pc.panel * pc.focal_images + i;
    if (table[entry].scale != 0.0) sum += blurred(i, entry, p, pc.size);
  }
  target[(pc.panel * pc.size.y + p.y) * pc.size.x + p.x] = sum;
}
