#version 450
#extension GL_GOOGLE_include_directive : require
// One (weighted) SART iteration for panel j, equation 4:
// x_j <- clamp(x_j + (target_j - sum_k x_k * c~_kj) / beta_j, 0, max_value), reading all panels
// of the previous iterate from `source`. Entries kernel_base + k * N + j of the table hold c~_kj.
#include "layer_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D next;  // stacked as source
layout(std430, set = 0, binding = 4) readonly buffer Target { vec4 target[]; };
layout(push_constant) uniform Params {
  ivec2 size;
  int panel;
  int panels;
  int kernel_base;
  float inv_beta;
  float max_value;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  vec4 forward = vec4(0.0);
  for (int k = 0; k < pc.panels; ++k)
    forward += blurred(k, pc.kernel_base + k * pc.panels + pc.panel, p, pc.size);
  int index = (pc.panel * pc.size.y + p.y) * pc.size.x + p.x;
  ivec2 texel = ivec2(p.x, pc.panel * pc.size.y + p.y);
  vec4 x = imageLoad(source, texel) + pc.inv_beta * (target[index] - forward);
  imageStore(next, texel, clamp(x, vec4(0.0), vec4(pc.max_value)));
}
