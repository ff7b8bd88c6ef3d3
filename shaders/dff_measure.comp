#version 450
// Depth from focus, step 1: the focus measure of every pixel of every captured focal image,
// the squared modified Laplacian of its luma (dff_luma.comp). Images are stacked vertically in
// one atlas; one dispatch covers all.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, r32f) uniform readonly image2D luma_atlas;
layout(set = 0, binding = 1, r32f) uniform writeonly image2D measure;
layout(push_constant) uniform Params {
  ivec2 size;  // of one focal image
  int images;
} pc;

float luma(ivec2 p, int row0) {
  p = clamp(p, ivec2(0), pc.size - 1);
  return imageLoad(luma_atlas, p + ivec2(0, row0)).r;
}

void main() {
  ivec2 g = ivec2(gl_GlobalInvocationID.xy);
  if (g.x >= pc.size.x || g.y >= pc.size.y * pc.images) return;
  int image_index = g.y / pc.size.y;
  int row0 = image_index * pc.size.y;
  ivec2 p = ivec2(g.x, g.y - row0);
  float centre = 2.0 * luma(p, row0);
  float lx = abs(centre - luma(p + ivec2(-1, 0), row0) - luma(p + ivec2(1, 0), row0));
  float ly = abs(centre - luma(p + ivec2(0, -1), row0) - luma(p + ivec2(0, 1), row0));
  float ml = lx + ly;
  imageStore(measure, g, vec4(ml * ml));
}
