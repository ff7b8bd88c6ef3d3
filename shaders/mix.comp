#version 450
// Mixing of one rendered focal image with the captured one (paper section 5.2), per pixel:
// - over: the rendered premultiplied RGBA over the captured colour;
// - phantom: the rendered pixel is discarded where the real surface there is nearer than the
//   virtual content (occlusion only);
// - paper: every real pixel y nearer than the virtual content at x covers x with its defocus
//   PSF at this focus (a disk of its CoC radius): the virtual colour and alpha at x are
//   attenuated by the summed coverage beta, so the captured colour, which already holds the
//   real foreground's blur, shows through (the in-focus case, beta = 1 at the pixel itself, is
//   the occlusion). Virtual pixels in front of the real pixel are never covered by it.
// Virtual depth: the filter's alpha-weighted diopters (premultiplied). Real depth: diopters,
// 0 = far. Images of a stack are stacked vertically in one atlas; one dispatch per image.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D rendered;
layout(set = 0, binding = 1, r32f) uniform readonly image2D virtual_depth;
layout(set = 0, binding = 2, r32f) uniform readonly image2D real_depth;
// Holds the captured stack; mixed in place where there is virtual content.
layout(set = 0, binding = 3, rgba32f) uniform image2D mixed;
// 1 / (sum of the disk weights) of radius 0.5 + k / 16 px (mixer.cpp: psf_normalizers). A
// storage texel buffer: lavapipe loads a storage-buffer element lane by lane, with a branch per
// lane, and a texel with one gather.
layout(set = 0, binding = 4, r32f) uniform readonly imageBuffer inv_norms;
// The nearest real depth within the widest reach of any focal image (mix_reach.comp).
layout(set = 0, binding = 5, r32f) uniform readonly image2D nearest_real;
layout(push_constant) uniform Params {
  ivec2 size;
  int image_index;
  int mode;  // 0 over, 1 phantom, 2 paper
  float focus_D;
  float coc_px_per_D;  // CoC radius in px per diopter of defocus
  float tolerance_D;   // the real surface must be nearer by more than this to occlude
  int reach;           // the largest radius of any real pixel's PSF, px (whole)
} pc;

const float alpha_floor = 1e-6;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, pc.size))) return;
  ivec2 q = p + ivec2(0, pc.image_index * pc.size.y);
  vec4 v = imageLoad(rendered, q);
  if (v.a <= alpha_floor) return;  // the captured colour stays
  vec3 c = imageLoad(mixed, q).rgb;
  if (pc.mode != 0) {
    float virtual_D = imageLoad(virtual_depth, q).r / v.a;
    float above = virtual_D + pc.tolerance_D;
    float beta = 0.0;
    if (pc.mode == 1) {
      beta = imageLoad(real_depth, p).r > above ? 1.0 : 0.0;
    } else if (imageLoad(nearest_real, p).r > above) {  // else no real pixel nearby is nearer
      for (int dy = -pc.reach; dy <= pc.reach; ++dy)
        for (int dx = -pc.reach; dx <= pc.reach; ++dx) {
          ivec2 y = p + ivec2(dx, dy);
          if (any(lessThan(y, ivec2(0))) || any(greaterThanEqual(y, pc.size))) continue;
          float real_D = imageLoad(real_depth, y).r;
          if (real_D <= above) continue;
          int k = int(round(max(pc.coc_px_per_D * abs(real_D - pc.focus_D) - 0.5, 0.0) * 16.0));
          k = min(k, (pc.reach - 1) * 16);  // radius <= reach - 0.5: the disk fits the loop
          float r = 0.5 + float(k) / 16.0;
          float w = clamp(r + 0.5 - length(vec2(dx, dy)), 0.0, 1.0);
          beta += w * imageLoad(inv_norms, k).r;
        }
    }
    v *= 1.0 - min(beta, 1.0);
  }
  imageStore(mixed, q, vec4(v.rgb + (1.0 - v.a) * c, 1.0));
}
