#version 450
// Depth from focus, step 0: the square-root encoded luma of every captured image (so that dark
// and bright texture count alike), once, for the focus measure's five reads per pixel.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D captured;
layout(set = 0, binding = 1, r32f) uniform writeonly image2D luma;
layout(push_constant) uniform Params {
  ivec2 size;  // of the whole atlas
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, pc.size))) return;
  vec3 c = max(imageLoad(captured, p).rgb, vec3(0.0));
  imageStore(luma, p, vec4(sqrt(dot(c, vec3(0.2126, 0.7152, 0.0722)))));
}
