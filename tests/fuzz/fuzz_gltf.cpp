// glTF / GLB models (tinygltf underneath), loaded as the importer does.
#include "engine/scene/gltf_loader.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const bool binary = size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F';
  const auto model = mrfs::fuzz::as_file(data, size, binary ? "model.glb" : "model.gltf");
  (void)mrfs::scene::load_gltf(model);
  return 0;
}
