#version 450
// Depth from focus, before the seed: along each row, the lowest and highest confident estimate
// within edge_radius px (edges clamped); dff_seed.comp takes them along columns, which gives
// the span over the square in 2 (2r + 1) reads instead of (2r + 1)^2.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D estimate;  // D, confidence
layout(set = 0, binding = 1, r32f) uniform writeonly image2D row_lowest;
layout(set = 0, binding = 2, r32f) uniform writeonly image2D row_highest;
layout(push_constant) uniform Params {
  ivec2 size;
  int edge_radius;
  float min_confidence;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, pc.size))) return;
  float lo = 3.4e38, hi = -3.4e38;  // stays so where no estimate in reach is confident
  for (int dx = -pc.edge_radius; dx <= pc.edge_radius; ++dx) {
    vec2 n = imageLoad(estimate, ivec2(clamp(p.x + dx, 0, pc.size.x - 1), p.y)).rg;
    if (n.g < pc.min_confidence) continue;
    lo = min(lo, n.r);
    hi = max(hi, n.r);
  }
  imageStore(row_lowest, p, vec4(lo));
  imageStore(row_highest, p, vec4(hi));
}
