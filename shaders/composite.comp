#version 450
// Composites the premultiplied render over the captured background: out = c + (1 - a) * bg.

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D render_color;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D background;
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D composite;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, imageSize(composite)))) return;
  vec4 c = imageLoad(render_color, p);
  vec4 bg = imageLoad(background, p);
  imageStore(composite, p, vec4(c.rgb + (1.0 - c.a) * bg.rgb, 1.0));
}
