#version 450
// Depth from focus, between the estimate and the fill: which estimates are kept. A pixel is
// kept (D, weight 1, fixed) where its confidence reaches the minimum and the confident estimates
// within `edge_radius` px span at most `max_step_D`: next to a depth edge the window mixes the
// measures of both sides and the estimate is unreliable, so the fill decides there, guided by
// the sharp colour edge. Every other pixel starts empty (0, 0). Writes both fill states. The
// span is taken along columns over the row spans of dff_edge_rows.comp.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D estimate;  // D, confidence
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D state_a;
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D state_b;
layout(set = 0, binding = 3, r32f) uniform readonly image2D row_lowest;
layout(set = 0, binding = 4, r32f) uniform readonly image2D row_highest;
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
    for (int dy = -pc.edge_radius; dy <= pc.edge_radius; ++dy) {
      ivec2 q = ivec2(p.x, clamp(p.y + dy, 0, pc.size.y - 1));
      lo = min(lo, imageLoad(row_lowest, q).r);
      hi = max(hi, imageLoad(row_highest, q).r);
    }
    keep = hi - lo <= pc.max_step_D;
  }
  vec4 s = keep ? vec4(e.r, 1.0, 1.0, 0.0) : vec4(0.0);
  imageStore(state_a, p, s);
  imageStore(state_b, p, s);
}
