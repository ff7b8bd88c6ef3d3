#version 450
#extension GL_GOOGLE_include_directive : require
// Edge dilation, one iteration: every empty, occluded plane pixel takes the average colour and
// alpha of the non-empty pixels of its plane within a size x size window; all other pixels are
// copied, so the destination atlas is the whole MPI after the iteration.
#include "mpi_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D source;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D destination;
layout(set = 0, binding = 2, r32f) uniform readonly image2D primary_plane;
layout(push_constant) uniform Params {
  ivec2 size;
  int columns;
  int planes;
  int radius;  // (size - 1) / 2
} pc;

void main() {
  ivec2 a = ivec2(gl_GlobalInvocationID.xy);
  ivec2 cell = a / pc.size;
  int plane = cell.x + cell.y * pc.columns;
  if (cell.x >= pc.columns || plane >= pc.planes) return;
  ivec2 p = a - cell * pc.size;
  vec4 v = imageLoad(source, a);
  if (v.a == 0.0 && int(imageLoad(primary_plane, p).r) > plane) {
    vec4 sum = vec4(0.0);
    float count = 0.0;
    for (int dy = -pc.radius; dy <= pc.radius; ++dy)
      for (int dx = -pc.radius; dx <= pc.radius; ++dx) {
        ivec2 q = p + ivec2(dx, dy);
        if (!inside(q, pc.size)) continue;
        vec4 s = imageLoad(source, atlas_pixel(plane, q, pc.columns, pc.size));
        if (s.a > 0.0) {
          sum += s;
          count += 1.0;
        }
      }
    if (count > 0.0) v = sum / count;
  }
  imageStore(destination, a, v);
}
