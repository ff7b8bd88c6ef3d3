#version 450
// Writes premultiplied colour + alpha (attachment 0) and linear depth in metres along the
// view axis (attachment 1) and the drawing entity's id, for picking (attachment 2). Phantom
// occluders use a pipeline that masks attachment 0.

layout(location = 0) in vec3 in_view_position;
layout(location = 1) in vec3 in_view_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_color;

layout(set = 0, binding = 0) uniform Frame {
  mat4 projection;
  vec4 light_dir_view;
} frame;
layout(set = 1, binding = 0) uniform sampler2D base_color_texture;

layout(push_constant) uniform Draw {
  mat4 model_view;
  vec4 base_color;
  vec4 params;
} draw;

layout(location = 0) out vec4 out_color;
layout(location = 1) out float out_linear_depth;
layout(location = 2) out float out_entity_id;

void main() {
  vec4 color = draw.base_color * in_color * texture(base_color_texture, in_uv);
  // glTF alpha modes: OPAQUE ignores alpha, MASK is opaque where alpha >= cutoff and absent
  // elsewhere, BLEND keeps alpha for the "over" blend state of its pipeline.
  if (draw.params.z == 1.0 && color.a < draw.params.x) discard;
  if (draw.params.z != 2.0) color.a = 1.0;
  if (draw.params.y < 0.5) {
    vec3 n = in_view_normal;
    // Meshes without normals are shaded flat from the surface's screen-space derivatives.
    if (dot(n, n) < 1e-12) n = cross(dFdx(in_view_position), dFdy(in_view_position));
    n = normalize(n);
    if (dot(n, -in_view_position) < 0.0) n = -n;  // light both sides
    float ambient = frame.light_dir_view.w;
    float diffuse = max(dot(n, -normalize(frame.light_dir_view.xyz)), 0.0);
    color.rgb *= ambient + (1.0 - ambient) * diffuse;
  }
  out_color = vec4(color.rgb * color.a, color.a);
  out_linear_depth = -in_view_position.z;
  out_entity_id = draw.params.w;
}
