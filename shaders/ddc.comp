#version 450
#extension GL_GOOGLE_include_directive : require
// Depth-dependent convolution (the baseline): every pixel of the single all-in-focus view
// gathers a disk of its own CoC for one focal image.
#include "mpi_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D view_color;
layout(set = 0, binding = 1, rg32f) uniform readonly image2D view_depth;  // metres in r
layout(set = 0, binding = 2, rgba16f) uniform writeonly image2D focal;
// dx, dy, distance, index one past the last tap of this tap's ring
layout(std430, set = 0, binding = 3) readonly buffer Taps { vec4 taps[]; };
layout(push_constant) uniform Params {
  ivec2 size;
  int focal_columns;
  int focal_image;
  float focus_D;
  float coc_px_per_D;  // CoC diameter in pixels per diopter of defocus
  float near_D;        // object distances are clamped to [far_D, near_D]
  float far_D;
  int tap_count;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  float z = imageLoad(view_depth, p).r;
  float object_D = clamp(isinf(z) ? 0.0 : 1.0 / z, pc.far_D, pc.near_D);
  float radius = 0.5 * pc.coc_px_per_D * abs(object_D - pc.focus_D);
  float area = disk_area(radius);
  vec4 sum = vec4(0.0);
  for (int i = 0; i < pc.tap_count;) {
    int ring_end = int(taps[i].w);
    // Whole rings while they fit in the area, then the straddling ring's fraction.
    float weight = min(1.0, (area - float(i)) / float(ring_end - i));
    for (int k = i; k < ring_end; ++k) {
      ivec2 q = p + ivec2(taps[k].xy);
      if (inside(q, pc.size)) sum += weight * imageLoad(view_color, q);
    }
    if (weight < 1.0) break;
    i = ring_end;
  }
  imageStore(focal, atlas_origin(pc.focal_image, pc.focal_columns, pc.size) + p, sum / area);
}
