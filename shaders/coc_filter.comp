#version 450
#extension GL_GOOGLE_include_directive : require
// CoC filtering of one MPI plane into one or more focal images, composited "over" what the
// planes behind it left there. The blurs of a dispatch are sorted by radius and the taps by
// distance, so each blur's whole rings extend the running sum of the previous one: every tap
// of the widest disk is loaded once. The sorted method passes all focal images of a
// plane at once; the naive one dispatches each blur separately.
//
// Real-world occlusion (mixing, paper section 5.2) is decided here, before any blur is
// composited: where the real surface at an output pixel is nearer than this plane, the plane's
// blurred colour is not composited there, so the blur of virtual content behind a real object
// never lands on it. Alongside the colour, the alpha-weighted diopters of what was composited
// are kept (premultiplied, like the colour): the mixing pass needs the virtual depth.
#include "mpi_common.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(set = 0, binding = 0, rgba16f) uniform readonly image2D mpi;
layout(set = 0, binding = 1, rgba16f) uniform image2D focal;
layout(std430, set = 0, binding = 2) readonly buffer Taps { vec4 taps[]; };  // dx, dy, ...
struct Blur {
  float ring_weight;
  float inv_area;      // 1 / disk_area(radius)
  int ring_d2;         // for coc_filter_spans.comp, as whole_d2
  int whole_d2;
  ivec2 focal_origin;  // where the focal image starts in its atlas
  int focal_image;
  int full_end;        // taps [0, full_end) have weight 1
  int ring_end;        // taps [full_end, ring_end), the partial ring, have weight ring_weight
  int unused0, unused1, unused2;
};
layout(std430, set = 0, binding = 3) readonly buffer Blurs { Blur blurs[]; };
layout(set = 0, binding = 4, r32ui) uniform readonly uimageBuffer tile_list;
layout(set = 0, binding = 5, rg32f) uniform readonly image2D real_depth;  // r: D; 0: far or none
layout(set = 0, binding = 6, r32f) uniform image2D focal_depth;  // alpha * D, atlas as `focal`
// Whether to keep focal_depth (FocalStackSetup::keep_depth): a constant, so that the pipeline
// without it has none of its code (lavapipe runs both sides of a branch, masked).
layout(constant_id = 0) const bool write_depth = true;
layout(push_constant) uniform Params {
  ivec2 size;
  ivec2 tiles;
  ivec2 plane_origin;  // where the plane starts in the MPI atlas
  int plane;
  int first_blur;
  int blur_count;
  float plane_D;
  float hidden_above_D;  // the real surface hides the plane where it is nearer than this
} pc;

vec4 tap(ivec2 p) {
  return inside(p, pc.size) ? imageLoad(mpi, pc.plane_origin + p) : vec4(0.0);
}

void main() {
  // Over with an empty layer changes nothing: only the tiles that a kernel of this plane can
  // reach content from are dispatched (mpi_tile_reach.comp), one workgroup each.
  int per_plane = pc.tiles.x * pc.tiles.y;
  const uint tile = imageLoad(tile_list, pc.plane * per_plane + int(gl_WorkGroupID.x)).r;
  ivec2 p = unpack_tile(tile) * 16 + ivec2(gl_LocalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  if (imageLoad(real_depth, p).r > pc.hidden_above_D) return;
  // running: the sum of taps [0, next). A blur's partial ring is summed once and then becomes
  // part of the running sum, since every wider blur holds it whole (or straddles the same ring).
  vec4 running = vec4(0.0), whole = vec4(0.0), ring = vec4(0.0);
  int next = 0, ring_start = -1;
  for (int b = pc.first_blur; b < pc.first_blur + pc.blur_count; ++b) {
    Blur blur = blurs[b];
    if (blur.full_end != ring_start) {
      for (; next < blur.full_end; ++next) running += tap(p + ivec2(taps[next].xy));
      whole = running;
      ring = vec4(0.0);
      for (; next < blur.ring_end; ++next) ring += tap(p + ivec2(taps[next].xy));
      running = whole + ring;
      ring_start = blur.full_end;
    }
    vec4 layer = (whole + blur.ring_weight * ring) * blur.inv_area;
    if (layer.a <= 0.0) continue;  // premultiplied: nothing to composite
    ivec2 q = blur.focal_origin + p;
    imageStore(focal, q, layer + (1.0 - layer.a) * imageLoad(focal, q));
    if (write_depth) {
      float behind = imageLoad(focal_depth, q).r;
      imageStore(focal_depth, q, vec4(layer.a * pc.plane_D + (1.0 - layer.a) * behind));
    }
  }
}
