#version 450
// Before the mixing passes: the nearest real depth (largest diopters) within `reach` pixels of
// each pixel, along rows (pass 0) then columns (pass 1). A virtual pixel in front of that
// needs no PSF gather: no real pixel whose blur can reach it is nearer.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, r32f) uniform readonly image2D source;
layout(set = 0, binding = 1, r32f) uniform writeonly image2D nearest;
layout(push_constant) uniform Params {
  ivec2 size;
  ivec2 direction;  // (1, 0): rows; (0, 1): columns
  int reach;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, pc.size))) return;
  float best = 0.0;
  for (int k = -pc.reach; k <= pc.reach; ++k) {
    ivec2 q = clamp(p + k * pc.direction, ivec2(0), pc.size - 1);
    best = max(best, imageLoad(source, q).r);
  }
  imageStore(nearest, p, vec4(best));
}
