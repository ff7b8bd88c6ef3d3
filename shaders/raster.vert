#version 450
// Rasterizes virtual content and phantom occluders for one rig camera view.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_color;

layout(set = 0, binding = 0) uniform Frame {
  mat4 projection;
  vec4 light_dir_view;  // xyz: direction the light travels, in view space; w: ambient
} frame;

layout(push_constant) uniform Draw {
  mat4 model_view;
  vec4 base_color;
  vec4 params;  // x: alpha cutoff, y: 1 = unlit (points, lines), z: alpha mode 0/1/2 = opaque/mask/blend,
                 // w: entity id (1-based draw index)
} draw;

layout(location = 0) out vec3 out_view_position;
layout(location = 1) out vec3 out_view_normal;
layout(location = 2) out vec2 out_uv;
layout(location = 3) out vec4 out_color;

void main() {
  vec4 view_position = draw.model_view * vec4(in_position, 1.0);
  out_view_position = view_position.xyz;
  // Inverse transpose keeps normals perpendicular under non-uniform scale; zero stays zero.
  out_view_normal = transpose(inverse(mat3(draw.model_view))) * in_normal;
  out_uv = in_uv;
  out_color = in_color;
  gl_Position = frame.projection * view_position;
  gl_PointSize = 1.0;
}
