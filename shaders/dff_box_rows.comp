#version 450
// Depth from focus, between steps 1 and 2: the focus measure summed along rows over 2w+1
// pixels (edges clamped), so that step 2 sums the window as 2w+1 of these.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, r32f) uniform readonly image2D measure;
layout(set = 0, binding = 1, r32f) uniform writeonly image2D row_sums;
layout(push_constant) uniform Params {
  ivec2 size;  // of one focal image
  int images;
  int window;
} pc;

void main() {
  ivec2 g = ivec2(gl_GlobalInvocationID.xy);
  if (g.x >= pc.size.x || g.y >= pc.size.y * pc.images) return;
  float sum = 0.0;
  for (int dx = -pc.window; dx <= pc.window; ++dx)
    sum += imageLoad(measure, ivec2(clamp(g.x + dx, 0, pc.size.x - 1), g.y)).r;
  imageStore(row_sums, g, vec4(sum));
}
