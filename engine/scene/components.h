// Scene components: plain structs, each registered with its fields in component_types() so
// that the .mrscene serializer and the editor inspector can walk them.
#pragma once

#include <cstdint>
#include <string>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "engine/core/entity.h"
#include "engine/core/reflection.h"

namespace mrfs::scene {

struct Name {
  std::string value;
};

// Local pose relative to the parent entity (or the world when parent is null), metres.
struct Transform {
  core::Entity parent = core::null_entity;
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};  // w, x, y, z
  glm::vec3 scale{1.0f};
};

// Geometry to draw: `asset` is a glTF/GLB path relative to the scene file and `node` the glTF
// node whose mesh is drawn; or asset "builtin:box" / "builtin:sphere" / "builtin:plane"
// (unit size, node ignored).
struct Mesh {
  std::string asset;
  int32_t node = 0;
};

enum class AlphaMode { opaque, mask, blend };

// Overrides the material of every primitive of the entity's mesh (glTF meshes keep their own
// materials when the entity has no Material).
struct Material {
  glm::vec4 base_color{1.0f};      // linear RGBA factor
  std::string base_color_texture;  // image path relative to the scene; empty: none
  AlphaMode alpha_mode = AlphaMode::opaque;
  float alpha_cutoff = 0.5f;
};

// Marks geometry as virtual content: rendered in colour, alpha and depth.
struct VirtualContent {
  bool visible = true;
};

// Geometry that stands for a real object: renders depth only, hiding virtual content behind it.
struct PhantomOccluder {
  bool enabled = true;
};

enum class Eye { left, right };
inline const char* eye_name(Eye eye) {
  return eye == Eye::left ? "left" : "right";
}

// A camera of the capture rig (looks down its local -Z, +Y up). Its world pose comes from the
// entity's Transform chain.
struct RigCamera {
  Eye eye = Eye::left;
  float fov_y_deg = 30.0f;  // the prototype's cameras see about 50 x 30 deg
  int32_t width_px = 1024;  // processing resolution of the paper
  int32_t height_px = 602;
  float aperture_mm = 3.3f;  // a 6 mm f/1.8 board lens, as on the prototype
  float near_m = 0.05f;
  float far_m = 100.0f;
};

// The layered display (both eyes alike): N panels spanning volume_D, centred at center_D (the
// gaze controller moves the centre to the user's vergence within the display FTL's range), and
// how its focal stack is decomposed onto the panels. runtime/display validates it.
enum class DisplaySolver {
  weighted_sart,  // SART with the focal-image weights of the paper's equation 3
  sart,           // conventional SART
  fourier,        // least squares per spatial frequency, then `iterations` SART refinements
};
struct DisplayLayout {
  int32_t panels = 2;
  float volume_D = 0.6f;
  float center_D = 1.5f;
  float ftl_min_D = 0.67f;
  float ftl_max_D = 4.0f;
  int32_t panel_width_px = 1440;
  int32_t panel_height_px = 1440;
  float fov_x_deg = 50.0f;
  float fov_y_deg = 30.0f;
  int32_t processing_width_px = 1024;
  int32_t processing_height_px = 602;
  float pupil_mm = 4.0f;
  float stack_spacing_D = 0.1f;
  DisplaySolver solver = DisplaySolver::weighted_sart;
  int32_t iterations = 4;
  int32_t weighted_iterations = 3;  // weighted_sart: the first ones weighted, the rest plain
};

// The recorded capture that stands in for the real world when the scene is played back:
// a capture folder relative to the scene file, and which frame to show.
struct CaptureBackground {
  std::string capture;
  int32_t frame = 0;
};

// How virtual content is rendered as a focal stack (paper section 5.1). One per scene; a scene
// without it renders with these defaults.
enum class FocalStackMethod {
  five,    // MPI filled from the camera centre view and four views on the aperture rim
  stereo,  // MPI filled from the camera centre view and the other eye's centre view
  ddc,     // depth-dependent convolution of the centre view: the fast, lower-quality fallback
  accum,   // accumulation over a grid of views across the aperture: the offline ground truth
};
enum class CocFilter {
  sorted,  // per plane, CoCs of all focal images in ascending order, each reusing the last sum
  naive,   // every plane blurred separately for every focal image
  spans,   // each disk summed row by row from the plane's row prefix sums: O(r) a pixel
};
struct FocalStackSettings {
  FocalStackMethod method = FocalStackMethod::five;
  // spans by default: in eval render at 1024x602 it is faster than sorted in every case, with
  // the same result to rounding; sorted stays for reproducing Table 1 as published.
  CocFilter filter = CocFilter::spans;
  int32_t mpi_planes = 32;
  float mpi_near_D = 5.0f;  // planes equally spaced in diopters from mpi_far_D to mpi_near_D
  float mpi_far_D = 0.1f;
  int32_t dilation_iterations = 3;
  int32_t dilation_size = 5;  // odd kernel width in pixels
  int32_t accum_grid = 31;    // accum: grid x grid views over the aperture's bounding square
};

// Where the depth of the real world comes from, per eye, and how the rendered focal stack is
// mixed with the captured one (paper section 5.2). One per scene; a scene without it mixes with
// `paper` from its PhantomOccluder geometry if it has any, else plain `over`.
enum class RealDepthSource {
  phantom,  // the scene's PhantomOccluder geometry rendered to depth; far where there is none
  capture,  // the depth channel (Z, metres) recorded with the capture's frames
  focus,    // depth from focus, estimated from the captured focal stack itself
};
enum class MixMode {
  over,     // the rendered stack "over" the captured one; real objects never occlude
  phantom,  // virtual content behind the real surface is hidden (occlusion only)
  paper,    // occlusion, and the defocus blur of real pixels spread over virtual ones behind
};
struct RealDepth {
  RealDepthSource source = RealDepthSource::phantom;
  MixMode mix = MixMode::paper;
  float min_confidence = 0.2f;  // focus: pixels below it are filled from confident neighbours
};

// Moves an entity over time, for the synthetic capture that films a scene: the Transform is the
// pose at t = 0; at time t the translation adds amplitude_m * sin(2 pi t / period_s + phase_rad)
// and the rotation turns by spin_deg_s * t about spin_axis (in the parent frame).
struct Animation {
  glm::vec3 amplitude_m{0.0f};
  float period_s = 2.0f;
  float phase_rad = 0.0f;
  glm::vec3 spin_axis{0.0f, 1.0f, 0.0f};
  float spin_deg_s = 0.0f;
};

// Every reflected component type, in serialization order.
const core::TypeRegistry& component_types();

}  // namespace mrfs::scene
