#version 450
// Depth from focus, between the estimate and the fill: which estimates are kept. A pixel is
// kept (D, weight 1, fixed) where its confidence reaches the minimum and the confident estimates
// within `edge_radius` px span at most `max_step_D`: next to a depth edge the window mixes the
// measures of both sides and the estimate is unreliable, so the fill decides there, guided by
// the sharp colour edge. Every other pixel starts empty (0, 0). Writes both fill states.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D estimate;  // D, confidence
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D state_a;
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D state_b;
layout(push_constant) uniform Params {
  ivec2 size;
  int edge_radius;
  float min_confidence;
  float max_step_D;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, pc.size))) return;
  vec2 e = imageLoad(estimate, p).rg;
  bool keep = e.g >= pc.min_confidence;
  if (keep) {
    float lo = e.r, hi = e.r;
    for (int dy = -pc.edge_radius; dy <= pc.edge_radius; ++dy)
      for (int dx = -pc.edge_radius; dx <= pc.edge_radius; ++dx) {
        ivec2 q = clamp(p + ivec2(dx, dy), ivec2(0), pc.size - 1);
        vec2 n = imageLoad(estimate, q).rg;
        if (n.g < pc.min_confidence) continue;
        lo = min(lo, n.r);
        hi = max(hi, n.r);
      }
    keep = hi - lo <= pc.max_step_D;
  }
  vec4 s = keep ? vec4(e.r, 1.0, 1.0, 0.0) : vec4(0.0);
  imageStore(state_a, p, s);
  imageStore(state_b, p, s);
}
