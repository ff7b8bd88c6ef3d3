#version 450
// Depth from focus, step 3: one pass of the edge-aware fill of unconfident pixels. State per
// pixel: (D, weight, fixed). Fixed pixels (confident estimates) keep their depth; the others
// take the average of the 3x3 taps `step` pixels apart, weighted by each tap's weight and by
// how alike the guide colours are (a Gaussian of their distance), and as weight the
// average weight of the taps. Passes with steps 1, 2, 4, ... reach far in few passes. Both
// state images start as the first state, so fixed pixels are never written again.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D state_in;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D guide;
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D state_out;
layout(push_constant) uniform Params {
  ivec2 size;
  int step_px;
  float inv_two_sigma_sq;  // 1 / (2 sigma^2), sigma in square-root encoded colour
} pc;

vec3 encoded(ivec2 p) {
  return sqrt(max(imageLoad(guide, p).rgb, vec3(0.0)));
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, pc.size))) return;
  vec4 s = imageLoad(state_in, p);
  if (s.b > 0.5) return;  // fixed: both states hold it from the start
  vec3 g = encoded(p);
  float depth_sum = 0.0, weight_sum = 0.0, similarity_sum = 0.0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      ivec2 q = p + ivec2(dx, dy) * pc.step_px;
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, pc.size))) continue;
      vec4 t = imageLoad(state_in, q);
      vec3 d = encoded(q) - g;
      float similarity = exp(-dot(d, d) * pc.inv_two_sigma_sq);
      depth_sum += similarity * t.g * t.r;
      weight_sum += similarity * t.g;
      similarity_sum += similarity;
    }
  float depth = weight_sum > 0.0 ? depth_sum / weight_sum : 0.0;
  imageStore(state_out, p, vec4(depth, weight_sum / similarity_sum, 0.0, 0.0));
}
